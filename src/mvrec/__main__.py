"""``python -m mvrec …``: the same command line as the ``mvrec`` entry point."""

import sys

from mvrec.cli import main

if __name__ == "__main__":
    sys.exit(main())
