"""The package version (one place: the package, its caches and its files read it here)."""

__version__ = "0.1.0"
