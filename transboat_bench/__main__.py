"""``python -m transboat_bench``: the ``transboat-bench`` CLI."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
