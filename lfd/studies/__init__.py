"""Command-line studies that sit on top of the stages and the Python API (lfd-eval, ...)."""
