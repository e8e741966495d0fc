"""Walknet host simulator: six unmodified firmware leg agents on a simulated CAN bus."""

__version__ = "0.2.0.dev0"
"""The one place of the version: pyproject.toml reads it (dynamic), the commands' --version
report the installed package's metadata (package_version), CHANGELOG.md has a section for it."""


def package_version() -> str:
    """The version in the installed package's metadata (what pip installed), else __version__."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("walknet-sim")
    except PackageNotFoundError:
        return __version__


def add_version_flag(parser) -> None:
    """--version on an argparse parser: "<prog> <package_version()>" on stdout, exit 0. The
    metadata is read only when the flag is given (it costs a scan of sys.path)."""
    import argparse
    import sys

    class _Version(argparse.Action):
        def __call__(self, p, namespace, values, option_string=None):
            print(f"{p.prog} {package_version()}", file=sys.stdout)
            p.exit()

    parser.add_argument("--version", action=_Version, nargs=0, default=argparse.SUPPRESS,
                        help="print the version (from the installed package's metadata) and exit")
