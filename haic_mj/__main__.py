"""``python -m haic_mj``: the ``haic-mj`` command line (:mod:`haic_mj.cli`)."""

import sys

from haic_mj.cli import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
