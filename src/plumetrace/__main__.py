"""``python -m plumetrace``: the same as the ``plumetrace`` command."""

from plumetrace.cli import run

run()
