"""The tool's version, written into every generated file and report."""

__all__ = ["__version__"]

__version__ = "0.1.0"
