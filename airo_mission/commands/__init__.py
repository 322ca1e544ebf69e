"""One module per ``airo-mission`` sub-command; each has ``register(subparsers)``."""
