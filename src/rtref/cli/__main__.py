"""``python -m rtref.cli``: the command line, as the ``rtref`` script runs it."""

import sys

from rtref.cli import main

sys.exit(main())
