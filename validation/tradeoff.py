"""Speed against care: each arm's false declarations and median T_D as ratios of the AMP's, on the same worlds.

Reads Monte Carlo output directories (``results.parquet``, or the journal of a stopped run): one of them holds
the AMP (``strategy`` = ``amp``, the reference), the others any arms (a grid's points, or strategies). Every arm is
compared with the AMP on the worlds (scenario, seed) both flew, which must be the same worlds (equal
``world_seed``). Prints one line per arm (declared, false, median T_D and median error of the correct
declarations, and the two ratios) overall and on ``--preset``, and with ``--out`` draws both as a scatter, with
issue 25's target region (false at most 0.75x, T_D at most 0.4x the AMP's) shaded; the arms of one grid (the same
strategy and grid keys) share a colour and a marker, and a ring marks an arm flown at its strategy's defaults.

    python validation/tradeoff.py runs/amp-reference runs/amp-bayes-window runs/amp-bayes-patch \\
        runs/amp-bayes-likelihood runs/amp-bayes-moves runs/amp-bayes-spread runs/amp-bayes-leaf --preset MSN009 \\
        --out docs/images/amp-bayes-tradeoff.png
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from strategy_targets import REFERENCE, fail, fmt, load, ratios, stats  # validation/, beside this script

from plumetrace.errors import ConfigError
from plumetrace.outputs import check_writable, written_whole
from plumetrace.planner.params import PlannerParams
from plumetrace.registry import strategy_parameter

FALSE_TARGET, T_D_TARGET = 0.75, 0.4
#: the draws that make a world, beside its seed: two runs' rows of one (scenario, seed) must agree on them
WORLD = ("world_seed", "source_north", "source_east", "start_north", "start_east", "flow_direction_deg", "flow_speed")
MARKERS = "osD^vP"

World = tuple[str, int]


def arm_name(row: dict[str, Any]) -> str:
    """An arm's label: its strategy, followed by its grid point's own values (``amp-bayes: mass=0.6``)."""
    strategy = str(row["strategy"])
    point = row["point"]
    if point in ("scenario parameters", f"strategy={strategy}"):
        return strategy
    parts = [p.removeprefix(f"{strategy}.") for p in point.split(", ") if not p.startswith("strategy=")]
    return f"{strategy}: {', '.join(parts)}"


def grid_point(name: str) -> tuple[str, list[tuple[str, str]]]:
    """An arm label's strategy and its grid values, ``(key, value)`` in order (``amp-bayes: mass=0.6`` ->
    ``("amp-bayes", [("mass", "0.6")])``)."""
    strategy, _, point = name.partition(": ")
    return strategy, [(key, value) for key, _, value in (part.partition("=") for part in point.split(", ") if part)]


def family(name: str) -> str:
    """The grid an arm belongs to: its strategy and its keys (``amp-bayes: mass x exponent``)."""
    strategy, values = grid_point(name)
    return f"{strategy}: {' x '.join(key for key, _ in values)}" if values else strategy


def at_defaults(name: str) -> bool:
    """Whether every grid value of arm ``name`` is its key's default (the strategy's own table, or
    ``[planner]``): the point the strategy flies when nothing is set."""
    strategy, values = grid_point(name)
    planner = PlannerParams.specs()
    for key, value in values:
        found = strategy_parameter(f"{strategy}.{key}")
        spec = found[2] if found is not None else planner.get(key)
        try:
            if spec is None or float(value) != float(spec.default):
                return False
        except ValueError:
            return False
    return True


def arms(dirs: list[Path]) -> tuple[dict[World, dict[str, Any]], dict[str, dict[World, dict[str, Any]]]]:
    """The AMP's rows (the point that flies it at its defaults) and every other arm's, keyed by world."""
    by_arm: dict[str, dict[World, dict[str, Any]]] = {}
    seen: dict[tuple[str, World], Path] = {}
    for d in dirs:
        for r in load(d):
            name, world = arm_name(r), (r["scenario"], r["seed"])
            if (name, world) in seen:
                fail(f"{d}: {name} flew {world} again (also in {seen[name, world]}): give each arm once")
            seen[name, world] = d
            by_arm.setdefault(name, {})[world] = r
    reference = by_arm.pop(REFERENCE, None)
    if reference is None:
        fail(f"none of {', '.join(map(str, dirs))} flies the reference {REFERENCE!r} at its defaults")
    if not by_arm:
        fail(f"{', '.join(map(str, dirs))}: no arm besides {REFERENCE!r} to compare")
    for name, rows in by_arm.items():
        for world, r in rows.items():
            ref = reference.get(world)
            k = next((k for k in WORLD if ref is not None and ref.get(k) != r.get(k)), None)
            if k is not None and ref is not None:
                fail(f"{name}: {world} is another world than the reference's ({k} {r.get(k)} != {ref.get(k)})")
    return reference, by_arm


def compare(
    reference: dict[World, dict[str, Any]], others: dict[str, dict[World, dict[str, Any]]], preset: str | None
) -> dict[str, tuple[dict[str, Any], dict[str, Any]]]:
    """Each arm's stats (with its ratios to the AMP's) and the AMP's, on the worlds both flew (of ``preset``)."""
    out = {}
    for name, rows in sorted(others.items()):
        worlds = sorted(w for w in rows if w in reference and (preset is None or w[0] == preset))
        if not worlds:
            where = "" if preset is None else f" of {preset}"
            fail(f"{name}: no world{where} that the reference {REFERENCE!r} flew too")
        ref, st = stats([reference[w] for w in worlds]), stats([rows[w] for w in worlds])
        st["false_ratio"], st["T_D_ratio"] = ratios(st, ref)
        out[name] = (st, ref)
    return out


def report(title: str, out: dict[str, tuple[dict[str, Any], dict[str, Any]]]) -> None:
    print(f"\n{title}:")
    last_ref = None
    for name, (s, ref) in out.items():
        if ref != last_ref:
            print(
                f"  {REFERENCE} on {ref['n']} worlds: declared {ref['declared']}, false {ref['false']}, "
                f"T_D {fmt(ref['T_D'])} s, error of the correct {fmt(ref['error'], 1)} m"
            )
            last_ref = ref
        print(
            f"  {name}: declared {s['declared']}/{s['n']}, false {s['false']} ({fmt(s['false_ratio'], 2)}x), "
            f"T_D {fmt(s['T_D'])} s ({fmt(s['T_D_ratio'], 2)}x), error of the correct {fmt(s['error'], 1)} m"
        )


def figure(panels: list[tuple[str, dict[str, tuple[dict[str, Any], dict[str, Any]]]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 5.6), squeeze=False)
    for ax, (title, out) in zip(axes[0], panels, strict=True):
        pts = {n: s for n, (s, _) in out.items() if s["false_ratio"] is not None and s["T_D_ratio"] is not None}
        xmax = max([1.2, *(s["false_ratio"] * 1.1 for s in pts.values())])
        ymax = max([1.2, *(s["T_D_ratio"] * 1.1 for s in pts.values())])
        ax.fill_between([0.0, FALSE_TARGET], 0.0, T_D_TARGET, color="#2ca02c", alpha=0.15, lw=0)
        ax.text(0.02 * xmax, 0.02 * ymax, "issue 25's target", color="#2ca02c", fontsize=8, va="bottom")
        ax.axvline(1.0, color="0.6", lw=0.8, ls=":")
        ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
        ax.plot([1.0], [1.0], marker="*", ms=14, color="k", ls="none", label=f"{REFERENCE} (the paper)")
        colours = plt.get_cmap("tab10")
        families = sorted({family(name) for name in pts})
        for i, fam in enumerate(families):
            xy = [(s["false_ratio"], s["T_D_ratio"]) for name, s in sorted(pts.items()) if family(name) == fam]
            x, y = zip(*xy, strict=True)
            ax.plot(x, y, MARKERS[i % len(MARKERS)], color=colours(i % 10), ms=6, alpha=0.85, ls="none",
                    label=f"{fam} ({len(xy)})")  # fmt: skip
        defaults = {grid_point(name)[0]: s for name, s in sorted(pts.items()) if at_defaults(name)}
        for strategy, s in defaults.items():
            ax.plot(s["false_ratio"], s["T_D_ratio"], "o", ms=13, mfc="none", mec="k", mew=1.2,
                    label=f"{strategy} at its defaults")  # fmt: skip
        ax.set_xlim(0.0, xmax)
        ax.set_ylim(0.0, ymax)
        ax.set_xlabel(f"false declarations / the {REFERENCE}'s")
        ax.set_ylabel(f"median T_D / the {REFERENCE}'s")
        n = max((s["n"] for s, _ in out.values()), default=0)
        ax.set_title(f"{title}: {n} worlds, each arm paired with the {REFERENCE} world by world", fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
    fig.tight_layout()
    with written_whole(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="Monte Carlo output directories (one holds the AMP)")
    ap.add_argument("--preset", help="also compare on this scenario alone (e.g. MSN009)")
    ap.add_argument("--out", type=Path, help="the figure (PNG)")
    a = ap.parse_args()
    for d in a.runs:
        if not d.is_dir():
            fail(f"{d}: not a directory (a Monte Carlo output directory is expected)")
    if a.out is not None:
        if not a.out.parent.is_dir():
            fail(f"--out {a.out}: its directory does not exist")
        try:
            check_writable(a.out, force=True)
        except ConfigError as exc:
            fail(str(exc))
    reference, others = arms(a.runs)
    if a.preset is not None and not any(w[0] == a.preset for w in reference):
        known = ", ".join(sorted({w[0] for w in reference}))
        fail(f"--preset {a.preset!r}: not a scenario of the reference's runs ({known})")
    panels = [("all presets", compare(reference, others, None))]
    if a.preset is not None:
        panels.append((a.preset, compare(reference, others, a.preset)))
    for title, out in panels:
        report(title, out)
    if a.out is not None:
        figure(panels, a.out)
        print(f"\nfigure: {a.out}")


if __name__ == "__main__":
    main()
