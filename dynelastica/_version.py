"""The package version: the one source (pyproject.toml reads it; files and ``--version`` report it)."""

__version__ = "0.2.0"
