"""``python -m aw``: the command line (see ``aw.cli``)."""

import sys

from aw.cli import main

sys.exit(main())
