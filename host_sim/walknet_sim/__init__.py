"""Walknet host simulator: six unmodified firmware leg agents on a simulated CAN bus."""

__version__ = "0.1.0"
"""The one place of the version: pyproject.toml reads it (dynamic), the commands' --version
report the installed package's metadata (package_version), CHANGELOG.md has a section for it."""


def package_version() -> str:
    """The version in the installed package's metadata (what pip installed), else __version__."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("walknet-sim")
    except PackageNotFoundError:
        return __version__
