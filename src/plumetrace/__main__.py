"""``python -m plumetrace``: the same as the ``plumetrace`` command."""

import sys

from plumetrace.cli import main

sys.exit(main())
