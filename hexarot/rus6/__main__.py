"""``python -m hexarot.rus6 [FILE]``: (re)write the paper's description
(:func:`hexarot.rus6.paper.main`)."""

from .paper import main

if __name__ == "__main__":
    raise SystemExit(main())
