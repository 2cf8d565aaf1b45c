"""``python -m synergrid.cli`` runs the command line."""

import sys

from synergrid.cli import main

sys.exit(main())
