"""The ``plumetrace`` command: parses arguments, calls the library, prints. Nothing else lives here."""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Callable, Sequence

from plumetrace import __version__
from plumetrace.errors import ConfigError

Handler = Callable[[argparse.Namespace], int]


def _backseat(args: argparse.Namespace) -> int:
    from plumetrace.backseat.stdio import run
    from plumetrace.missionfile import load_mission
    from plumetrace.planner.amp import AdaptiveMissionPlanner

    mission = load_mission(args.mission)
    if isinstance(sys.stdin, io.TextIOWrapper):
        sys.stdin.reconfigure(errors="replace")  # undecodable bytes become a malformed line, not a crash
    run(AdaptiveMissionPlanner(mission), sys.stdin, sys.stdout, sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plumetrace",
        description="Moth-inspired chemical plume tracing: the Adaptive Mission Planner of Li, Farrell, Pang "
        "and Arrieta, a simulated near-shore ocean, and the paper's evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"plumetrace {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "backseat",
        help="run the planner on protocol v1 over stdin/stdout",
        description="Read protocol v1 messages (JSON Lines) on stdin, write one command per "
        "planning cycle (and the declaration) on stdout; skipped lines are reported on stderr.",
    )
    p.add_argument(
        "--mission",
        required=True,
        metavar="FILE.toml",
        help="mission file (or the name of a bundled one: MSN007r2-MSN009, MSN010)",
    )
    p.set_defaults(handler=_backseat)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler: Handler = args.handler
    try:
        return handler(args)
    except ConfigError as exc:
        print(f"plumetrace {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"plumetrace {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
