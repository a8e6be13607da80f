"""The ``plumetrace`` command: parses arguments, calls the library, prints. Nothing else lives here."""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from plumetrace import __version__
from plumetrace.errors import ConfigError

Handler = Callable[[argparse.Namespace], int]
#: Files that mark a directory as holding a run.
RUN_FILES = (Path("log.parquet"), Path("summary.json"), Path("trajectory.png"))


def _backseat(args: argparse.Namespace) -> int:
    from plumetrace.backseat.stdio import run
    from plumetrace.missionfile import load_mission
    from plumetrace.planner.amp import AdaptiveMissionPlanner

    mission = load_mission(args.mission)
    if isinstance(sys.stdin, io.TextIOWrapper):
        sys.stdin.reconfigure(errors="replace")  # undecodable bytes become a malformed line, not a crash
    run(AdaptiveMissionPlanner(mission), sys.stdin, sys.stdout, sys.stderr)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from plumetrace.scenario import load_scenario
    from plumetrace.sim import simulate
    from plumetrace.summary import print_summary, write_run

    scenario = load_scenario(args.scenario)
    out_dir = prepare_out_dir(args.out or f"runs/{scenario.name}-seed{args.seed}", args.force)
    with progress_bar(scenario.duration_s, f"{scenario.name} seed {args.seed}") as update:
        result = simulate(scenario, args.seed, progress=update)
    paths = write_run(result, out_dir)
    print_summary(result, paths, sys.stdout)
    if result.status in ("blew_up", "lost"):
        print(
            f"plumetrace simulate: error: {result.message}; the log of what ran is in {paths['log']}", file=sys.stderr
        )
        return 1
    return 0


def prepare_out_dir(path: str, force: bool) -> Path:
    """Create the output directory; refuse (exit 2) to overwrite an earlier run without ``--force``."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", path, "exists and is not a directory")
    earlier = [p.name for p in RUN_FILES if (out / p).exists()] if out.is_dir() else []
    if earlier and not force:
        raise ConfigError("--out", path, f"holds an earlier run ({', '.join(earlier)}); use --force to replace it")
    out.mkdir(parents=True, exist_ok=True)
    return out


@contextlib.contextmanager
def progress_bar(total_s: float, label: str) -> Iterator[Callable[[float], None]]:
    """A tqdm bar over simulated seconds on stderr (shown only on a terminal)."""
    from tqdm import tqdm

    with tqdm(total=round(total_s), desc=label, unit="sim s", disable=None, leave=False, file=sys.stderr) as bar:

        def update(t: float) -> None:
            bar.update(max(0, round(t) - bar.n))

        yield update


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

    p = sub.add_parser(
        "simulate",
        help="fly a simulated mission: log, trajectory figure and summary",
        description="Simulate a mission in the simulated ocean, write its log (Parquet), its "
        "trajectory figure and a summary, and print the summary.",
    )
    p.add_argument(
        "--scenario",
        default="MSN008r1",
        metavar="NAME|FILE",
        help="a preset name (see 'plumetrace scenarios') or a scenario file (default: MSN008r1)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the world (default: 0)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/SCENARIO-seedN)")
    p.add_argument("--force", action="store_true", help="replace an earlier run in DIR")
    p.set_defaults(handler=_simulate)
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
