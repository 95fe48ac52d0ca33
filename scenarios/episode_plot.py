"""The picture of one episode: the trajectory over the plume, with detections, the particle
cloud, the declaration ellipse, the start, the estimate and the true source."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scenarios.episode import Episode, declaration_waypoints
from vehicle_model import plume as plume_model

GRID_STEP_M = 0.5
MAX_PARTICLES_DRAWN = 1500


def plot_episode(episode: Episode, path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    s = episode.scenario
    d = s.domain
    xs = np.arange(d.x_min_m, d.x_max_m + GRID_STEP_M / 2, GRID_STEP_M)
    ys = np.arange(d.y_min_m, d.y_max_m + GRID_STEP_M / 2, GRID_STEP_M)
    conc = plume_model.concentration_grid(episode.world.river.state, xs, ys, s.sensor.depth_m)
    fig, ax = plt.subplots(figsize=(11, 11 * (d.y_max_m - d.y_min_m) / (d.x_max_m - d.x_min_m) + 1.2))
    floor = s.search.tau_d_gpm3 / 10
    image = ax.imshow(np.maximum(conc, floor), origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]),
                      norm=LogNorm(vmin=floor, vmax=max(conc.max(), floor * 10)), cmap="Greys", alpha=0.8)
    fig.colorbar(image, ax=ax, shrink=0.7, label="concentration at the end (g/m³)")
    if episode.belief is not None:
        particles, weights = episode.belief.particles, episode.belief.weights
        rng = np.random.default_rng(0)  # which particles to draw: cosmetic, not part of the episode
        pick = rng.choice(len(weights), size=min(MAX_PARTICLES_DRAWN, len(weights)), p=weights / weights.sum())
        ax.scatter(particles[pick, 0], particles[pick, 1], s=2, c="tab:orange", alpha=0.4, label="belief particles")
    traj = episode.trajectory
    ax.plot(traj[:, 1], traj[:, 2], "-", c="tab:blue", lw=1.2, label="trajectory")
    det = episode.detections
    if det.size:
        ax.scatter(det[:, 1], det[:, 2], s=8, c="tab:green", label=f"detections (≥ {s.search.tau_d_gpm3:g} g/m³)")
    ellipse = declaration_waypoints(episode)
    if ellipse:
        e = np.array(ellipse + ellipse[:1])
        ax.plot(e[:, 0], e[:, 1], "--", c="tab:purple", lw=1.5, label="declaration ellipse")
    m = episode.measures
    ax.plot(*m["start_xy"], "o", c="tab:blue", ms=8, label="start")
    ax.plot(*m["estimate_xy"], "x", c="k", ms=10, mew=2, label="estimate")
    ax.plot(*m["source_xy"], "*", c="tab:red", ms=16, label="source")
    if s.exclusion_radius_m > 0:
        ax.add_patch(plt.Circle(m["source_xy"], s.exclusion_radius_m, fill=False, ec="tab:red", ls=":"))
    ax.set(xlim=(d.x_min_m, d.x_max_m), ylim=(d.y_min_m, d.y_max_m), xlabel="x east (m)", ylabel="y north (m)",
           aspect="equal")
    ax.set_title(f"{s.id} {episode.strategy} ({episode.mode}), seed {episode.seed.campaign_seed}: "
                 f"{'success' if m['success'] else 'failure'} ({m['outcome']}), "
                 f"{m['travelled_distance_m']:.0f} m, {m['search_time_s']:.0f} s, "
                 f"error {m['localisation_error_m']:.1f} m", fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
