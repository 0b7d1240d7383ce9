"""``python -m dynelastica``: the command line (dynelastica/_cli.py)."""

from ._cli import entry_point

if __name__ == "__main__":
    entry_point()
