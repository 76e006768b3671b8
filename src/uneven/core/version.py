"""The package version (``uneven --version``; the same as ``pyproject.toml``'s, checked by a test)."""

VERSION = "0.1.0"
