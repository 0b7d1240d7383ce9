"""``python -m dynelastica``: the command line (dynelastica/_cli.py)."""

import sys

from ._cli import main

if __name__ == "__main__":
    sys.exit(main())
