"""granchain's version, as the installed package states it."""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("granchain")
except PackageNotFoundError:   # imported from a source tree that was never installed
    __version__ = "0+unknown"
