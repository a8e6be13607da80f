"""Speed against care: each arm's false declarations and median T_D as ratios of the AMP's, on the same worlds.

Reads Monte Carlo output directories (``results.parquet``, or the journal of a stopped run): one of them holds
the AMP (``strategy`` = ``amp``, the reference), the others any arms (a grid's points, or strategies). Every arm is
compared with the AMP on the worlds (scenario, seed) both flew, which must be the same worlds (equal
``world_seed``). Prints one line per arm (declared, false, median T_D and median error of the correct
declarations, and the two ratios) overall and on ``--preset``, and with ``--out`` draws both as a scatter, with
issue 25's target region (false at most 0.75x, T_D at most 0.4x the AMP's) shaded.

    python validation/tradeoff.py runs/amp-reference runs/amp-bayes-window --preset MSN009 \\
        --out docs/images/amp-bayes-tradeoff.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from strategy_targets import REFERENCE, fail, load, stats  # validation/, beside this script

FALSE_TARGET, T_D_TARGET = 0.75, 0.4


def arm_name(row: dict[str, Any]) -> str:
    """An arm's label: the grid point's values without the strategy (when one strategy is varied), else the
    strategy."""
    point = row["point"]
    if point in ("scenario parameters", f"strategy={row['strategy']}"):
        return str(row["strategy"])
    parts = [p for p in point.split(", ") if not p.startswith("strategy=")]
    return ", ".join(p.split(".", 1)[-1] for p in parts)


def arms(dirs: list[Path]) -> tuple[dict[tuple[str, int], dict[str, Any]], dict[str, dict[tuple[str, int], Any]]]:
    """The AMP's rows and every other arm's, keyed by world (scenario, seed)."""
    reference: dict[tuple[str, int], dict[str, Any]] = {}
    others: dict[str, dict[tuple[str, int], Any]] = {}
    for d in dirs:
        for r in load(d):
            world = (r["scenario"], r["seed"])
            if r["strategy"] == REFERENCE and arm_name(r) == REFERENCE:
                reference[world] = r
            else:
                others.setdefault(arm_name(r), {})[world] = r
    if not reference:
        fail(f"none of {', '.join(map(str, dirs))} holds the reference strategy {REFERENCE!r}")
    if not others:
        fail(f"{', '.join(map(str, dirs))}: no arm besides {REFERENCE!r} to compare")
    for name, rows in others.items():
        for world, r in rows.items():
            ref = reference.get(world)
            if ref is not None and ref["world_seed"] != r["world_seed"]:
                seeds = f"world_seed {r['world_seed']} != {ref['world_seed']}"
                fail(f"{name}: world {world} is not the reference's ({seeds})")
    return reference, others


def ratios(ref_rows: list[dict[str, Any]], rows: list[dict[str, Any]]) -> dict[str, Any]:
    s, ref = stats(rows), stats(ref_rows)
    s["false_ratio"] = s["false"] / ref["false"] if ref["false"] else None
    s["T_D_ratio"] = s["T_D"] / ref["T_D"] if s["T_D"] is not None and ref["T_D"] else None
    return s


def compare(
    reference: dict[tuple[str, int], dict[str, Any]], others: dict[str, dict[tuple[str, int], Any]], preset: str | None
) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """The AMP's stats and each arm's (with its ratios), on the worlds both flew (of ``preset`` only if given)."""
    out = {}
    ref_all = None
    for name, rows in sorted(others.items()):
        worlds = sorted(w for w in rows if w in reference and (preset is None or w[0] == preset))
        ref_rows = [reference[w] for w in worlds]
        out[name] = ratios(ref_rows, [rows[w] for w in worlds])
        ref_all = stats(ref_rows) if ref_all is None else ref_all
    assert ref_all is not None
    return ref_all, out


def report(title: str, ref: dict[str, Any], out: dict[str, dict[str, Any]]) -> None:
    def r(v: float | None) -> str:
        return "-" if v is None else f"{v:.2f}"

    print(f"\n{title}: {REFERENCE} declared {ref['declared']}/{ref['n']}, {ref['false']} false, T_D {ref['T_D']:.0f} s")
    for name, s in out.items():
        td = "-" if s["T_D"] is None else f"{s['T_D']:.0f}"
        err = "-" if s["error"] is None else f"{s['error']:.1f}"
        print(
            f"  {name}: declared {s['declared']}/{s['n']}, false {s['false']} ({r(s['false_ratio'])}x), "
            f"T_D {td} s ({r(s['T_D_ratio'])}x), error of the correct {err} m"
        )


def figure(panels: list[tuple[str, dict[str, dict[str, Any]]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 5.6), squeeze=False)
    for ax, (title, out) in zip(axes[0], panels, strict=True):
        pts = {n: s for n, s in out.items() if s["false_ratio"] is not None and s["T_D_ratio"] is not None}
        xmax = max([1.2, *(s["false_ratio"] * 1.1 for s in pts.values())])
        ymax = max([1.2, *(s["T_D_ratio"] * 1.1 for s in pts.values())])
        ax.fill_between([0.0, FALSE_TARGET], 0.0, T_D_TARGET, color="#2ca02c", alpha=0.15, lw=0)
        ax.text(0.02 * xmax, 0.02 * ymax, "issue 25's target", color="#2ca02c", fontsize=8, va="bottom")
        ax.axvline(1.0, color="0.6", lw=0.8, ls=":")
        ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
        ax.plot([1.0], [1.0], marker="*", ms=14, color="k", ls="none", label=f"{REFERENCE} (the paper)")
        colours = plt.get_cmap("tab20")
        for i, (name, s) in enumerate(sorted(pts.items())):
            ax.plot(s["false_ratio"], s["T_D_ratio"], "o", color=colours(i % 20), ms=6, label=name)
        ax.set_xlim(0.0, xmax)
        ax.set_ylim(0.0, ymax)
        ax.set_xlabel(f"false declarations / the {REFERENCE}'s")
        ax.set_ylabel(f"median T_D / the {REFERENCE}'s")
        n = max((s["n"] for s in out.values()), default=0)
        ax.set_title(f"{title}: {n} worlds, each arm paired with the {REFERENCE} world by world", fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
    fig.tight_layout()
    tmp = path.with_name(path.name + ".part")
    fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="Monte Carlo output directories (one holds the AMP)")
    ap.add_argument("--preset", help="also compare on this scenario alone (e.g. MSN009)")
    ap.add_argument("--out", type=Path, help="the figure (PNG)")
    a = ap.parse_args()
    for d in a.runs:
        if not d.is_dir():
            fail(f"{d}: not a directory (a Monte Carlo output directory is expected)")
    if a.out is not None and not a.out.parent.is_dir():
        fail(f"--out {a.out}: its directory does not exist")
    reference, others = arms(a.runs)
    if a.preset is not None and not any(w[0] == a.preset for w in reference):
        known = ", ".join(sorted({w[0] for w in reference}))
        fail(f"--preset {a.preset!r}: not a scenario of the reference's runs ({known})")
    panels = [("all presets", *compare(reference, others, None))]
    if a.preset is not None:
        panels.append((a.preset, *compare(reference, others, a.preset)))
    for title, ref, out in panels:
        report(title, ref, out)
    if a.out is not None:
        figure([(title, out) for title, _, out in panels], a.out)
        print(f"\nfigure: {a.out}")


if __name__ == "__main__":
    sys.exit(main())
