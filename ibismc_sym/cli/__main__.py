"""`python -m ibismc_sym.cli`, the same as `ibismc-synth`."""

import sys

from ibismc_sym.cli import main

__all__: list[str] = []

if __name__ == "__main__":  # not when a tool imports the module (pytest's doctest collection)
    sys.exit(main())
