"""The package version, in a leaf of its own: modules that write it (summary.json, the
``--version`` flag) import it from here, not from the package front module, whose lazy
API would otherwise close an import cycle. It imports nothing."""

__version__ = "0.1.0"
