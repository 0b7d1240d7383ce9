"""``python -m dynelastica``: the command line (dynelastica/_cli.py)."""

import sys

from ._cli import main

sys.exit(main())
