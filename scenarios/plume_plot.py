"""``osl plume``: pictures of the simulated plumes.

Top row: snapshots of the three regimes S1, S2, S3 side by side (as the paper's Figure 3), each after
its spin-up plus ``seconds``. Bottom row, for the chosen scenario over ``seconds``: the time-averaged
concentration, the fraction of time above the detection threshold tau_d (the active plume), and both
along the flow axis. Maps are at the sensor depth, on a log colour scale from tau_d/10; the white
contours are tau_d.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from autonomy.seeding import EpisodeSeed
from scenarios import catalog
from scenarios.catalog import Scenario
from vehicle_model import plume as pl

REGIMES = ("s1", "s2", "s3")


@dataclass(frozen=True)
class PlumeMaps:
    """Concentration maps (g/m^3, rows along y) of one scenario run."""

    scenario: Scenario
    x_m: np.ndarray
    y_m: np.ndarray
    snapshot: np.ndarray  # at the end of the run
    mean: np.ndarray | None = None  # time-averaged over the run (when averaged)
    detect_fraction: np.ndarray | None = None  # fraction of samples >= tau_d (when averaged)


def simulate(scenario: Scenario, seed: int, seconds: float, average: bool = True, sample_s: float = 1.0,
             resolution_m: float = 0.5) -> PlumeMaps:
    """Spin the plume up, run ``seconds`` more and map it; with ``average``, also sample the maps every
    ``sample_s`` for the time-averaged concentration and detection fraction."""
    if seconds < sample_s:
        raise ValueError(f"seconds must be at least the sampling interval {sample_s} s, got {seconds}")
    d = scenario.domain
    rng = EpisodeSeed(seed, 0, 0).generator("plume")
    state = pl.spin_up(pl.init_plume(d, scenario.source, scenario.flow, scenario.plume, rng), rng)
    xs = np.arange(d.x_min_m, d.x_max_m + 1e-9, resolution_m)
    ys = np.arange(d.y_min_m, d.y_max_m + 1e-9, resolution_m)
    depth, tau = scenario.sensor.depth_m, scenario.search.tau_d_gpm3
    if not average:
        state = pl.advance(state, seconds, rng)
        return PlumeMaps(scenario, xs, ys, pl.concentration_grid(state, xs, ys, depth))
    total = np.zeros((ys.size, xs.size))
    hits = np.zeros((ys.size, xs.size))
    n = int(round(seconds / sample_s))
    for _ in range(n):
        state = pl.advance(state, sample_s, rng)
        snapshot = pl.concentration_grid(state, xs, ys, depth)
        total += snapshot
        hits += snapshot >= tau
    return PlumeMaps(scenario, xs, ys, snapshot, total / n, hits / n)


def _draw_map(ax, maps: PlumeMaps, field: np.ndarray, title: str, norm, cmap: str):
    s = maps.scenario
    extent = (maps.x_m[0], maps.x_m[-1], maps.y_m[0], maps.y_m[-1])
    image = ax.imshow(np.ma.masked_less(field, norm.vmin), origin="lower", extent=extent, norm=norm, cmap=cmap,
                      interpolation="nearest", aspect="equal")
    ax.set_facecolor("#10131c")
    ax.plot(s.source.x_m, s.source.y_m, marker="*", color="#ff5a5a", markersize=11, linestyle="none",
            label="source")
    ax.plot(s.start.x_m, s.start.y_m, marker="^", color="#4fd1ff", markersize=8, linestyle="none", label="start")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x east (m)", fontsize=8)
    ax.set_ylabel("y north (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    return image


REGIME_NAMES = {"s1": "stable", "s2": "meandering", "s3": "turbulent"}


def axis_profile(maps: PlumeMaps, step_m: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance downstream of the source along the mean flow, and the time-mean concentration and
    detection fraction there (nearest map cell)."""
    s = maps.scenario
    ex, ey = np.cos(s.flow.direction_rad), np.sin(s.flow.direction_rad)
    dist = np.arange(0.0, np.hypot(maps.x_m[-1] - maps.x_m[0], maps.y_m[-1] - maps.y_m[0]), step_m)
    px, py = s.source.x_m + dist * ex, s.source.y_m + dist * ey
    inside = (px >= maps.x_m[0]) & (px <= maps.x_m[-1]) & (py >= maps.y_m[0]) & (py <= maps.y_m[-1])
    dist, px, py = dist[inside], px[inside], py[inside]
    spacing = maps.x_m[1] - maps.x_m[0]
    i = np.rint((px - maps.x_m[0]) / spacing).astype(int)
    j = np.rint((py - maps.y_m[0]) / spacing).astype(int)
    return dist, maps.mean[j, i], maps.detect_fraction[j, i]


def render(regimes: list[PlumeMaps], chosen: PlumeMaps, seconds: float) -> Figure:
    tau = chosen.scenario.search.tau_d_gpm3
    fig = Figure(figsize=(15, 6.4), layout="constrained")
    axes = fig.subplots(2, 3)
    conc_norm = LogNorm(vmin=tau / 10, vmax=tau * 100)
    for ax, maps in zip(axes[0], regimes, strict=True):
        name = REGIME_NAMES.get(maps.scenario.name, maps.scenario.name)
        image = _draw_map(ax, maps, maps.snapshot, f"{maps.scenario.id} ({name}): snapshot", conc_norm, "magma")
        ax.contour(maps.x_m, maps.y_m, maps.snapshot, levels=[tau], colors="white", linewidths=0.6)
    fig.colorbar(image, ax=axes[0].tolist(), shrink=0.9, label="concentration (g/m³)")
    s = chosen.scenario
    ax = axes[1, 0]
    mean_image = _draw_map(ax, chosen, chosen.mean, f"{s.id}: mean over {seconds:g} s", conc_norm, "magma")
    ax.contour(chosen.x_m, chosen.y_m, chosen.mean, levels=[tau], colors="white", linewidths=0.8)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.6)
    fig.colorbar(mean_image, ax=ax, shrink=0.9, label="mean (g/m³)")
    ax = axes[1, 1]
    frac_image = _draw_map(ax, chosen, chosen.detect_fraction, f"{s.id}: fraction of time ≥ τ_d",
                           LogNorm(vmin=0.01, vmax=1.0), "viridis")
    fig.colorbar(frac_image, ax=ax, shrink=0.9, label="detection fraction")
    ax = axes[1, 2]
    dist, mean, frac = axis_profile(chosen)
    ax.semilogy(dist, np.maximum(mean, 1e-3), color="#c2410c", label="mean concentration (g/m³)")
    ax.semilogy(dist, np.maximum(frac, 1e-3), color="#0f766e", label="fraction of time ≥ τ_d")
    ax.axhline(tau, color="#c2410c", linestyle=":", linewidth=1, label=f"τ_d = {tau:g} g/m³")
    start = np.hypot(s.start.x_m - s.source.x_m, s.start.y_m - s.source.y_m)
    ax.axvline(start, color="#4fd1ff", linewidth=1.2, label="start")
    ax.set_ylim(1e-3, 2e2)
    ax.set_title(f"{s.id}: on the flow axis", fontsize=10)
    ax.set_xlabel("distance downstream of the source (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"Filament plumes at the sensor depth ({s.sensor.depth_m:g} m); white contours: τ_d", fontsize=11)
    return fig


def plume_command(args: argparse.Namespace) -> int:
    for flag, value, low in (("--seconds", args.seconds, 1.0), ("--resolution", args.resolution, 0.05)):
        if not value >= low:
            print(f"osl: error: {flag} must be at least {low:g}, got {value:g}", file=sys.stderr)
            return 2
    chosen = catalog.load_scenario(args.scenario, args.scenario_dir)
    regimes = [simulate(catalog.load_scenario(name, args.scenario_dir), args.seed, args.seconds,
                        average=name == chosen.name, resolution_m=args.resolution) for name in REGIMES]
    maps = next((m for m in regimes if m.scenario.name == chosen.name), None)
    if maps is None:
        maps = simulate(chosen, args.seed, args.seconds, resolution_m=args.resolution)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    render(regimes, maps, args.seconds).savefig(out, dpi=args.dpi)
    print(f"wrote {out}")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("plume", help="picture the simulated plumes: S1-S3 snapshots and a scenario's averages")
    p.add_argument("--scenario", default="s3", help="scenario for the time-averaged maps (default s3)")
    p.add_argument("--seconds", type=float, default=300.0, help="simulated seconds after spin-up (default 300)")
    p.add_argument("--out", default="plume.png", help="output picture (PNG; default plume.png)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed of the plume generator (default 0)")
    p.add_argument("--resolution", type=float, default=0.5, help="map grid spacing in m (default 0.5)")
    p.add_argument("--dpi", type=int, default=90, help="picture resolution (default 90)")
    p.set_defaults(handler=plume_command)
