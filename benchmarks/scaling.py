"""How the world's cost per simulated second grows with the live filaments and with the domain (one core).

Run:  python benchmarks/scaling.py [--out docs/images/scaling.png] [--steps 200]

Cost per simulated second = wall seconds spent per second of simulated time at dt = 1 s (the default
``plume_dt_s``), split into its parts, each the mean over ``--steps`` steps of a developed plume:

- plume step: ``FilamentPlume.step`` (Poisson release, normals from the Generator, the update kernel);
- cell list: one rebuild of the query cell list per step (what the first query after a step pays);
- 9 queries: nine scalar ``concentration_at`` calls per simulated second (the 9 Hz fluorometer), at points
  inside the plume (random filaments' positions plus a metre of jitter);
- flow step: ``MeanderingFlow.step`` (right panel only; the left panel's flow is uniform and costs nothing).

Left panel, against live filaments (1e3 to 1e5): a steady plume in a uniform 0.1 m/s flow, n / 1000
filaments released per second into a domain 100 m long (so about n are alive), library defaults otherwise,
``floor = 0``. Right panel, against the domain: square domains of side 100 m to 1600 m with the default
meandering flow (8 m grid, 0.075 m/s toward 135 deg) and the default 2 g/min plume released near the
up-flow corner, spun up until the plume spans the domain or the floor bounds its length (at most 9000 s).
Prints both tables (Markdown) and writes the figure; with ``--pompy-rate`` (pompy's puff updates per second,
as printed by ``compare_pompy.py``) the left panel also shows pompy's cost for its update alone, n / rate.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bench_plume import machine_description
from plumetrace.world.flow import Flow, MeanderingFlow, UniformFlow
from plumetrace.world.plume import FilamentPlume, spin_up

ROOT = Path(__file__).resolve().parent.parent
PARTS = ("flow step", "plume step", "cell list", "9 queries")


def measure(plume: FilamentPlume, flow: Flow, steps: int, seed: int) -> dict[str, float]:
    """Mean wall seconds per simulated second (dt = 1 s) of each part, and the mean live filaments."""
    rng = np.random.default_rng(seed)
    totals = dict.fromkeys(PARTS, 0.0)
    live = 0
    for _ in range(steps):
        t0 = time.perf_counter()
        flow.step(1.0)
        t1 = time.perf_counter()
        plume.step(1.0)
        t2 = time.perf_counter()
        plume._build_cells()  # what the first query after a step pays
        t3 = time.perf_counter()
        f = plume.filaments()
        k = rng.integers(0, max(f.north.size, 1), 9)
        pts = (
            [(f.north[i] + rng.normal(), f.east[i] + rng.normal(), max(f.z[i] + rng.normal(0, 0.5), 0)) for i in k]
            if f.north.size
            else [(0.0, 0.0, 0.0)] * 9
        )
        t4 = time.perf_counter()
        for n, e, z in pts:
            plume.concentration_at(n, e, z)
        t5 = time.perf_counter()
        totals["flow step"] += t1 - t0
        totals["plume step"] += t2 - t1
        totals["cell list"] += t3 - t2
        totals["9 queries"] += t5 - t4
        live += plume.n_filaments
    out = {k: v / steps for k, v in totals.items()}
    out["total"] = sum(out[k] for k in PARTS)
    out["live"] = live / steps
    return out


def against_filaments(counts: list[int], steps: int) -> list[dict[str, float]]:
    rows = []
    for n in counts:
        flow = UniformFlow(0.1, 0.0)
        plume = FilamentPlume(flow, (5.0, 0.0), (0.0, 105.0, -60.0, 60.0), 1, release_rate=n / 1000.0, floor=0.0)
        spin_up(plume, flow, 1100.0, 1.0)
        rows.append(measure(plume, flow, steps, 2) | {"x": float(n)})
        print(f"  {n:>7,} target: {rows[-1]['live']:,.0f} live, {1e3 * rows[-1]['total']:.3f} ms per simulated s")
    return rows


def against_domain(sides: list[float], steps: int) -> list[dict[str, float]]:
    rows = []
    for side in sides:
        h = side / 2.0
        box = (-h, h, -h, h)
        flow = MeanderingFlow(box, 3)
        source = (0.35 * side, -0.35 * side)  # up-flow corner for flow toward 135 deg
        plume = FilamentPlume(flow, source, box, 4)
        spin_up(plume, flow, min(1.2 * math.sqrt(2) * 0.7 * side / flow.mean_speed, 9000.0), 1.0)
        nn, ne = flow.shape
        rows.append(measure(plume, flow, steps, 5) | {"x": side, "nodes": float(nn * ne)})
        print(
            f"  {side:>6.0f} m: {nn} x {ne} flow nodes, {rows[-1]['live']:,.0f} live, "
            f"{1e3 * rows[-1]['total']:.3f} ms per simulated s"
        )
    return rows


def table(rows: list[dict[str, float]], first: str, fmt: str) -> str:
    lines = [
        f"| {first} | live filaments | " + " | ".join(f"{p}, ms" for p in PARTS) + " | total, ms | real-time factor |",
        "|" + "---:|" * (len(PARTS) + 4),
    ]
    for r in rows:
        parts = " | ".join(f"{1e3 * r[p]:.3f}" for p in PARTS)
        lines.append(
            f"| {fmt.format(r['x'])} | {r['live']:,.0f} | {parts} | {1e3 * r['total']:.3f} | {1.0 / r['total']:,.0f}x |"
        )
    return "\n".join(lines)


def figure(
    fil: list[dict[str, float]], dom: list[dict[str, float]], path: Path, machine: str, pompy_rate: float | None
) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    styles = {
        "flow step": ("s-", "tab:purple"),
        "plume step": ("o-", "tab:blue"),
        "cell list": ("^-", "tab:orange"),
        "9 queries": ("v-", "tab:green"),
        "total": ("-", "black"),
    }
    for ax, rows, xlabel in (
        (axes[0], fil, "live filaments"),
        (axes[1], dom, "side of the square domain, m"),
    ):
        x = [r["live"] if ax is axes[0] else r["x"] for r in rows]
        for part, (style, colour) in styles.items():
            if ax is axes[0] and part == "flow step":
                continue
            ax.loglog(x, [1e3 * r[part] for r in rows], style, color=colour, label=part, lw=2 if part == "total" else 1,
                      ms=4)  # fmt: skip
        ax.axhline(1e3 / 200.0, color="grey", ls=":", lw=1)
        ax.text(x[-1], 1e3 / 200.0 * 1.15, "200x real time", color="grey", fontsize=7, ha="right")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("wall ms per simulated second (dt = 1 s)")
        ax.grid(True, which="both", alpha=0.3)
    if pompy_rate:
        n = np.array([fil[0]["live"], fil[-1]["live"]])
        axes[0].loglog(n, 1e3 * n / pompy_rate, "--", color="tab:red", label=f"pompy update alone ({pompy_rate:.3g}/s)")
    axes[0].set_title("against live filaments (uniform 0.1 m/s flow, default plume)", fontsize=10)
    axes[1].set_title("against domain size (default meandering flow and plume)", fontsize=10)
    ax2 = axes[1].twiny()
    ax2.set_xscale("log")
    ax2.set_xlim(axes[1].get_xlim())
    ax2.set_xticks([r["x"] for r in dom])
    ax2.set_xticklabels([f"{r['live'] / 1e3:.1f}k" for r in dom], fontsize=7)
    ax2.minorticks_off()
    ax2.set_xlabel("live filaments", fontsize=8)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].legend(fontsize=8, loc="upper left")
    fig.suptitle(f"plumetrace world cost, one core: {machine.removeprefix('machine: ')}", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "scaling.png")
    parser.add_argument("--steps", type=int, default=200, help="steps measured per point (default 200)")
    parser.add_argument(
        "--pompy-rate",
        type=float,
        default=None,
        help="pompy's puff updates per second from compare_pompy.py: drawn as its cost line on the left",
    )
    args = parser.parse_args()
    machine = machine_description()
    print(machine)
    print("against live filaments:")
    fil = against_filaments([1_000, 3_000, 10_000, 30_000, 100_000], args.steps)
    print("against domain size:")
    dom = against_domain([100.0, 200.0, 400.0, 800.0, 1600.0], args.steps)
    print()
    print(table(fil, "target live", "{:,.0f}"))
    print()
    print(table(dom, "domain side, m", "{:.0f}"))
    figure(fil, dom, args.out, machine, args.pompy_rate)
    print(f"\nfigure: {args.out}")


if __name__ == "__main__":
    main()
