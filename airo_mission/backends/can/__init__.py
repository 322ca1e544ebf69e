"""backends/can."""
