"""Pictures of a MAVLink mission (SITL or field), like the paper's Figures 7-9: the trajectory
with detections, belief particles and the declaration ellipse; an inverse-distance-weighted
map of all readings over the site; and the readings against the distance to the source."""

from __future__ import annotations

from pathlib import Path

import numpy as np

IDW_POWER = 2.0
IDW_STEP_M = 1.0


def idw_map(samples: np.ndarray, xs: np.ndarray, ys: np.ndarray, power: float = IDW_POWER) -> np.ndarray:
    """Inverse-distance-weighted interpolation of readings (rows: t, x, y, c) on the grid
    ``xs`` x ``ys``; shape (len(ys), len(xs)). A node on a sample takes its value."""
    gx, gy = np.meshgrid(xs, ys)
    d2 = (gx[..., None] - samples[:, 1]) ** 2 + (gy[..., None] - samples[:, 2]) ** 2
    exact = d2 < 1e-12
    w = 1.0 / np.maximum(d2, 1e-12) ** (power / 2)
    value = (w * samples[:, 3]).sum(-1) / w.sum(-1)
    hit = exact.any(-1)
    value[hit] = (exact * samples[:, 3]).sum(-1)[hit] / exact.sum(-1)[hit]
    return value


def plot_mission(result, extent: tuple[float, float, float, float], *, tau_d_gpm3: float, uScm_per_gpm3: float,
                 out_dir: str | Path, title: str) -> list[Path]:
    """The pictures of ``result`` (an ``autonomy.search.SearchResult``) over ``extent`` =
    (x_min, x_max, y_min, y_max) in local metres."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from autonomy.strategies.records import Behaviour

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = result.measures
    traj, samples, det = result.log.trajectory, result.log.samples, result.log.detections
    paths = []

    fig, ax = plt.subplots(figsize=(9, 6))
    if result.belief is not None:
        p, w = result.belief.particles, result.belief.weights
        pick = np.random.default_rng(0).choice(len(w), size=min(1500, len(w)), p=w / w.sum())  # cosmetic
        ax.scatter(p[pick, 0], p[pick, 1], s=2, c="tab:orange", alpha=0.4, label="belief particles")
    ax.plot(traj[:, 1], traj[:, 2], c="tab:blue", lw=1.2, label="trajectory")
    if det.size:
        ax.scatter(det[:, 1], det[:, 2], s=10, c="tab:green", label=f"detections (≥ {tau_d_gpm3:g} g/m³)")
    for d in result.mission.record:
        if d.behaviour is Behaviour.DECLARATION:
            e = np.array([*d.waypoints_m, d.waypoints_m[0]])
            ax.plot(e[:, 0], e[:, 1], "--", c="tab:purple", label="declaration ellipse")
            break
    if result.zone is not None:
        z = result.zone
        ax.add_patch(plt.Circle((z.x_m, z.y_m), z.radius_m, fill=False, ec="tab:red", ls=":", label="exclusion"))
    ax.plot(*traj[0, 1:], "o", c="tab:blue", ms=8, label="start")
    ax.plot(*m["estimate_xy"], "x", c="k", ms=10, mew=2, label="estimate")
    if m["source_xy"]:
        ax.plot(*m["source_xy"], "*", c="tab:red", ms=16, label="source")
    ax.set(xlim=extent[:2], ylim=extent[2:], aspect="equal",
           xlabel="x east (m)", ylabel="y north (m)", title=title)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    paths.append(out / "trajectory.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    if len(samples):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(14, 5))
        xs = np.arange(extent[0], extent[1] + IDW_STEP_M / 2, IDW_STEP_M)
        ys = np.arange(extent[2], extent[3] + IDW_STEP_M / 2, IDW_STEP_M)
        grid = idw_map(samples, xs, ys) * uScm_per_gpm3
        image = a1.imshow(grid, origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), cmap="viridis")
        fig.colorbar(image, ax=a1, shrink=0.8, label="excess conductivity (µS/cm)")
        a1.plot(traj[:, 1], traj[:, 2], c="w", lw=0.6, alpha=0.7)
        if m["source_xy"]:
            a1.plot(*m["source_xy"], "*", c="tab:red", ms=14)
        a1.set(title="(a) IDW map of all readings", xlabel="x east (m)", ylabel="y north (m)", aspect="equal")
        if m["source_xy"]:
            dist = np.hypot(samples[:, 1] - m["source_xy"][0], samples[:, 2] - m["source_xy"][1])
            a2.scatter(dist, samples[:, 3] * uScm_per_gpm3, s=4)
            a2.set(title="(b) readings against distance to the source (2 Hz)", xlabel="distance to source (m)",
                   ylabel="excess conductivity (µS/cm)")
        fig.tight_layout()
        paths.append(out / "readings.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths
