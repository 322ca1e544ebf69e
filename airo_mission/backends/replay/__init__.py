"""backends/replay."""
