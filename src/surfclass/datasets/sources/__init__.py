"""Loaders of the built-in datasets' source layouts (BorealTC, Kędzierski, Belyaev–Kushnarev, the demo)."""
