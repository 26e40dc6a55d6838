"""`python -m ibismc_sym.cli`, the same as `ibismc-synth`."""

import sys

from ibismc_sym.cli import main

sys.exit(main())
