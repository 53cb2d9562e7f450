"""The fx version, in a module with no imports so any part of fx can read it without importing the package root."""

__version__ = "0.1.0"
