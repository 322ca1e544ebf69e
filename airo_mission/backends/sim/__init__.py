"""backends/sim."""
