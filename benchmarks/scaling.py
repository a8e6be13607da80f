"""How the world's cost per simulated second grows with the live filaments, the threads and the domain.

Run:  python benchmarks/scaling.py [--out docs/images/scaling.png] [--steps 200]

Cost per simulated second = wall seconds spent per second of simulated time at dt = 1 s (the default
``plume_dt_s``), split into its parts, each the mean over the measured steps of a developed plume:

- plume step: ``FilamentPlume.step`` (Poisson release and the update kernel with its normals);
- 1st query: the first ``concentration_at`` after a step, which builds the cell list (of every filament, or
  from 50,000 live filaments on of a window around the vehicle);
- 8 queries: the other eight of the nine per simulated second (the 9 Hz fluorometer);
- flow step: ``MeanderingFlow.step`` (right panel only; the left panels' flow is uniform and costs nothing).

Left panels, against live filaments (1e3 to 1e6): a steady plume in a uniform 0.1 m/s flow, n / 1000 filaments
released per second into a domain 100 m long (so about n are alive), library defaults otherwise, ``floor = 0``;
the queries follow a vehicle crossing the plume at 1.5 m/s, 0.5 m off the bottom. Each plume is measured on one
thread and on every thread numba has (two copies of the same plume, stepped alternately), ``--steps`` steps
(fewer above 1e5: 2e7 filament updates at most). The middle panel is the speed-up, against the target of 1.7.
Right panel, against the domain: square domains of side 100 m to 1600 m with the default meandering flow (8 m
grid, 0.075 m/s toward 135 deg) and the default 2 g/min plume released near the up-flow corner, spun up until
the plume spans the domain or the floor bounds its length (at most 9000 s), one thread, the queries at random
filaments' positions. Prints the tables (Markdown) and writes the figure; with ``--pompy-rate`` (pompy's puff
updates per second, as printed by ``compare_pompy.py``) the left panel also shows pompy's cost for its update
alone, n / rate. The machine is shared: the load average is printed before and after.
"""

from __future__ import annotations

import argparse
import copy
import math
import time
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bench_plume import MachineWatch, machine_description, steady_plume
from plumetrace.world.flow import Flow, MeanderingFlow
from plumetrace.world.plume import FilamentPlume, spin_up
from plumetrace.world.threads import thread_limit

ROOT = Path(__file__).resolve().parent.parent
PARTS = ("flow step", "plume step", "1st query", "8 queries")
TARGET_SPEEDUP = 1.7
Points = Callable[[int, FilamentPlume], list[tuple[float, float, float]]]


def crossing(step: int, plume: FilamentPlume) -> list[tuple[float, float, float]]:
    """Nine points of a vehicle at 1.5 m/s crossing the left panels' plume (north 5-105 m) in 20 m legs."""
    out = []
    for q in range(9):
        t = step + q / 9.0
        k, r = divmod(1.5 * t, 20.0)
        east = (r if int(k) % 2 == 0 else 20.0 - r) - 10.0
        out.append((10.0 + (2.0 * k) % 90.0, east, 0.5))
    return out


def at_filaments(rng: np.random.Generator) -> Points:
    """Nine points per step at random filaments' positions plus a metre of jitter."""

    def points(step: int, plume: FilamentPlume) -> list[tuple[float, float, float]]:
        f = plume.filaments()
        if not f.north.size:
            return [(0.0, 0.0, 0.0)] * 9
        k = rng.integers(0, f.north.size, 9)
        return [(f.north[i] + rng.normal(), f.east[i] + rng.normal(), max(f.z[i] + rng.normal(0, 0.5), 0)) for i in k]

    return points


def measure_step(plume: FilamentPlume, flow: Flow, step: int, points: Points, totals: dict[str, float]) -> None:
    """One simulated second (dt = 1 s): flow, plume, nine queries; adds each part's wall time to ``totals``."""
    t0 = time.perf_counter()
    flow.step(1.0)
    t1 = time.perf_counter()
    plume.step(1.0)
    t2 = time.perf_counter()
    pts = points(step, plume)
    t3 = time.perf_counter()
    plume.concentration_at(*pts[0])
    t4 = time.perf_counter()
    for p in pts[1:]:
        plume.concentration_at(*p)
    t5 = time.perf_counter()
    totals["flow step"] += t1 - t0
    totals["plume step"] += t2 - t1
    totals["1st query"] += t4 - t3
    totals["8 queries"] += t5 - t4
    totals["live"] += plume.n_filaments


def summary(totals: dict[str, float], steps: int) -> dict[str, float]:
    out = {k: v / steps for k, v in totals.items()}
    out["total"] = sum(out[k] for k in PARTS)
    return out


def against_filaments(counts: list[int], steps: int, threads: int) -> list[dict[str, float]]:
    """Each count on one thread and on ``threads``: two copies of one plume, stepped alternately."""
    rows = []
    for n in counts:
        plume, flow = steady_plume(n, seed=1, threads=threads)
        runs = {1: (plume, flow), threads: copy.deepcopy((plume, flow))}
        runs[1][0].threads = 1
        totals = {t: dict.fromkeys((*PARTS, "live"), 0.0) for t in runs}
        m = max(10, min(steps, int(2e7 // n)))
        for s in range(m):
            for t, (p, f) in runs.items():
                measure_step(p, f, s, crossing, totals[t])
        row = {"x": float(n)}
        for t in runs:
            row |= {f"{k} @{t}": v for k, v in summary(totals[t], m).items()}
        rows.append(row)
        print(
            f"  {n:>9,} target: {row['live @1']:,.0f} live, {1e3 * row['total @1']:.3f} ms per simulated s on 1 "
            f"thread, {1e3 * row[f'total @{threads}']:.3f} ms on {threads} ({m} steps)"
        )
    return rows


def against_domain(sides: list[float], steps: int) -> list[dict[str, float]]:
    rows = []
    for side in sides:
        h = side / 2.0
        box = (-h, h, -h, h)
        flow = MeanderingFlow(box, 3)
        source = (0.35 * side, -0.35 * side)  # up-flow corner for flow toward 135 deg
        plume = FilamentPlume(flow, source, box, 4, threads=1)
        spin_up(plume, flow, min(1.2 * math.sqrt(2) * 0.7 * side / flow.mean_speed, 9000.0), 1.0)
        nn, ne = flow.shape
        totals = dict.fromkeys((*PARTS, "live"), 0.0)
        points = at_filaments(np.random.default_rng(5))
        for s in range(steps):
            measure_step(plume, flow, s, points, totals)
        rows.append({f"{k} @1": v for k, v in summary(totals, steps).items()} | {"x": side, "nodes": float(nn * ne)})
        print(
            f"  {side:>6.0f} m: {nn} x {ne} flow nodes, {rows[-1]['live @1']:,.0f} live, "
            f"{1e3 * rows[-1]['total @1']:.3f} ms per simulated s"
        )
    return rows


def table(rows: list[dict[str, float]], first: str, fmt: str, threads: int) -> str:
    head = f"| {first} | threads | live filaments | " + " | ".join(f"{p}, ms" for p in PARTS)
    lines = [head + " | total, ms | real-time factor |", "|" + "---:|" * (len(PARTS) + 5)]
    for r in rows:
        for t in sorted({1, threads}):
            if f"total @{t}" not in r:
                continue
            parts = " | ".join(f"{1e3 * r[f'{p} @{t}']:.3f}" for p in PARTS)
            lines.append(
                f"| {fmt.format(r['x'])} | {t} | {r[f'live @{t}']:,.0f} | {parts} | {1e3 * r[f'total @{t}']:.3f} | "
                f"{1.0 / r[f'total @{t}']:,.0f}x |"
            )
    return "\n".join(lines)


def figure(
    fil: list[dict[str, float]],
    dom: list[dict[str, float]],
    path: Path,
    machine: str,
    threads: int,
    pompy_rate: float | None,
) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    styles = {
        "flow step": ("s-", "tab:purple"),
        "plume step": ("o-", "tab:blue"),
        "1st query": ("^-", "tab:orange"),
        "8 queries": ("v-", "tab:green"),
        "total": ("-", "black"),
    }
    for ax, rows, xlabel in ((axes[0], fil, "live filaments"), (axes[2], dom, "side of the square domain, m")):
        x = [r["live @1"] if ax is axes[0] else r["x"] for r in rows]
        for part, (style, colour) in styles.items():
            if ax is axes[0] and part == "flow step":
                continue
            label = f"{part}, 1 thread" if ax is axes[0] else part
            ax.loglog(x, [1e3 * r[f"{part} @1"] for r in rows], style, color=colour, label=label,
                      lw=2 if part == "total" else 1, ms=4)  # fmt: skip
        ax.axhline(1e3 / 50.0, color="grey", ls=":", lw=1)
        ax.text(x[-1], 1e3 / 50.0 * 1.15, "50x real time", color="grey", fontsize=7, ha="right")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("wall ms per simulated second (dt = 1 s)")
        ax.grid(True, which="both", alpha=0.3)
    x = [r["live @1"] for r in fil]
    if threads > 1:
        axes[0].loglog(x, [1e3 * r[f"total @{threads}"] for r in fil], "--", color="black", lw=2,
                       label=f"total, {threads} threads")  # fmt: skip
        axes[1].semilogx(x, [r["plume step @1"] / r[f"plume step @{threads}"] for r in fil], "o-", color="tab:blue",
                         label="plume step")  # fmt: skip
        axes[1].semilogx(x, [r["total @1"] / r[f"total @{threads}"] for r in fil], "-", color="black", lw=2,
                         label="total")  # fmt: skip
    axes[1].axhline(TARGET_SPEEDUP, color="tab:red", ls=":", lw=1)
    axes[1].text(x[0], TARGET_SPEEDUP * 1.01, f"target {TARGET_SPEEDUP:g}x", color="tab:red", fontsize=7)
    axes[1].set_ylim(0.5, max(2.2, threads + 0.2))
    axes[1].set_xlabel("live filaments")
    axes[1].set_ylabel(f"speed-up, {threads} threads against 1")
    axes[1].grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=8, loc="upper left")
    if pompy_rate:
        n = np.array([x[0], x[-1]])
        axes[0].loglog(n, 1e3 * n / pompy_rate, "--", color="tab:red", label=f"pompy update alone ({pompy_rate:.3g}/s)")
    axes[0].set_title("against live filaments (uniform 0.1 m/s flow, default plume)", fontsize=10)
    axes[1].set_title(f"{threads} threads against one", fontsize=10)
    axes[2].set_title("against domain size (meandering flow, 1 thread)", fontsize=10)
    ax2 = axes[2].twiny()
    ax2.set_xscale("log")
    ax2.set_xlim(axes[2].get_xlim())
    ax2.set_xticks([r["x"] for r in dom])
    ax2.set_xticklabels([f"{r['live @1'] / 1e3:.1f}k" for r in dom], fontsize=7)
    ax2.minorticks_off()
    ax2.set_xlabel("live filaments", fontsize=8)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[2].legend(fontsize=8, loc="upper left")
    fig.suptitle(f"plumetrace world cost: {machine.removeprefix('machine: ')}", fontsize=8)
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
    threads = thread_limit()
    print(machine)
    watch = MachineWatch()
    print(f"against live filaments (1 and {threads} threads):")
    fil = against_filaments([1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000], args.steps, threads)
    print("against domain size (1 thread):")
    dom = against_domain([100.0, 200.0, 400.0, 800.0, 1600.0], args.steps)
    print(f"{watch.report()}")
    print()
    print(table(fil, "target live", "{:,.0f}", threads))
    print()
    for r in fil:
        sp = r["plume step @1"] / r[f"plume step @{threads}"]
        tot = r["total @1"] / r[f"total @{threads}"]
        print(
            f"speed-up on {threads} threads at {r['live @1']:,.0f} live: plume step {sp:.2f}x, total {tot:.2f}x "
            f"(target {TARGET_SPEEDUP:g}x: ratios {sp / TARGET_SPEEDUP:.2f}, {tot / TARGET_SPEEDUP:.2f})"
        )
    print()
    print(table(dom, "domain side, m", "{:.0f}", 1))
    figure(fil, dom, args.out, machine, threads, args.pompy_rate)
    print(f"\nfigure: {args.out}")


if __name__ == "__main__":
    main()
