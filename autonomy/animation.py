"""An animation of a search, made by replaying it (``autonomy.replay``): the particles, the estimate
and its 2-sigma ellipse, the trajectory, the readings (detections in colour) and the behaviour
being flown, over time. GIF through Pillow, MP4 through ffmpeg (when it is on the PATH).

Replaying rather than recording as it flies keeps the search loop free of drawing: the replay takes
the recorded decisions exactly (or says where it does not), so the frames are those of the search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autonomy.replay import ReplaySetup, load_mission, replay
from autonomy.tick_inputs import TickInputs

PARTICLES_DRAWN = 400
DEFAULT_FRAMES = 120
DEFAULT_FPS = 8
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}


@dataclass(frozen=True)
class Frame:
    time_s: float  # mission clock
    position_m: tuple[float, float]
    particles_xy: np.ndarray | None  # (PARTICLES_DRAWN, 2) source positions, or None without belief
    estimate_xy: np.ndarray | None
    cov_xy: np.ndarray | None  # weighted covariance of the source position
    behaviour: str


def replay_frames(inputs: TickInputs, setup: ReplaySetup, frames: int = DEFAULT_FRAMES):
    """Replay and keep about ``frames`` evenly spaced snapshots; returns (result, frames)."""
    if frames < 2:
        raise ValueError(f"an animation needs at least 2 frames, got {frames}")
    every = max(1, (len(inputs) - 1) // frames)
    kept: list[Frame] = []

    def snapshot(search, vehicle) -> None:
        if vehicle.row % every and vehicle.row != len(inputs) - 1:
            return
        record = search.mission.record
        behaviour = str(record[-1].behaviour) if len(record) else "-"
        b = search.belief
        particles = estimate = cov = None
        if b is not None:
            xy, w = b.particles[:, :2], b.weights
            estimate = w @ xy
            d = xy - estimate
            cov = (d * w[:, None]).T @ d
            pick = np.linspace(0, len(xy) - 1, min(PARTICLES_DRAWN, len(xy))).astype(int)
            particles = np.array(xy[pick])
        kept.append(Frame(vehicle.time_s - search.start_s, vehicle.position_m(), particles, estimate, cov, behaviour))

    result = replay(inputs, setup, on_tick=snapshot)
    return result, kept


def write_animation(frames: list[Frame], samples: np.ndarray, out: str | Path, *, tau_d_gpm3: float,
                    extent: tuple[float, float, float, float], title: str, source_xy=None,
                    fps: int = DEFAULT_FPS) -> Path:
    """Draw ``frames`` with the ``samples`` (rows t, x, y, c on the mission clock) read by then."""
    out = Path(out)
    writer_name = WRITERS.get(out.suffix.lower())
    if writer_name is None:
        raise ValueError(f"{out}: an animation is written as .gif or .mp4, not {out.suffix or 'no suffix'!r}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.patches import Ellipse

    if not animation.writers.is_available(writer_name):
        raise RuntimeError(f"{out}: the {writer_name} writer is not available (MP4 needs ffmpeg on the PATH); "
                           "write a .gif instead")
    if not frames:
        raise ValueError("no frames to draw")
    fig, ax = plt.subplots(figsize=(7, 5.5))
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    if source_xy is not None:
        ax.plot(*source_xy, marker="*", color="gold", markeredgecolor="k", markersize=16, zorder=5, label="source")
    cloud = ax.scatter([], [], s=3, color="tab:blue", alpha=0.3, label="particles")
    misses = ax.scatter([], [], s=4, color="0.6", label=f"reading < {tau_d_gpm3:g} g/m³")
    hits = ax.scatter([], [], s=14, color="tab:red", label="detection")
    (path,) = ax.plot([], [], color="k", lw=1.0, label="path")
    (boat,) = ax.plot([], [], marker="o", color="k", markersize=6)
    (estimate,) = ax.plot([], [], marker="x", color="tab:purple", markersize=10, mew=2, label="estimate")
    ellipse = Ellipse((0, 0), 0, 0, fill=False, color="tab:purple", lw=1.5)
    ax.add_patch(ellipse)
    label = ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)
    traj = np.array([f.position_m for f in frames])
    t_samples = samples[:, 0] if samples.size else np.empty(0)

    def draw(i: int):
        f = frames[i]
        path.set_data(traj[:i + 1, 0], traj[:i + 1, 1])
        boat.set_data([f.position_m[0]], [f.position_m[1]])
        seen = samples[t_samples <= f.time_s] if samples.size else np.empty((0, 4))
        detected = seen[:, 3] >= tau_d_gpm3
        misses.set_offsets(seen[~detected, 1:3] if len(seen) else np.empty((0, 2)))
        hits.set_offsets(seen[detected, 1:3] if len(seen) else np.empty((0, 2)))
        extra = ""
        if f.particles_xy is not None:
            cloud.set_offsets(f.particles_xy)
            estimate.set_data([f.estimate_xy[0]], [f.estimate_xy[1]])
            values, vectors = np.linalg.eigh(f.cov_xy)
            ellipse.set_center(tuple(f.estimate_xy))
            ellipse.width, ellipse.height = 4 * np.sqrt(np.maximum(values, 0.0))
            ellipse.angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
            extra = f"  U = {math.sqrt(max(np.trace(f.cov_xy), 0.0)):.1f} m"
        label.set_text(f"{title}\nt = {f.time_s:6.1f} s  {f.behaviour}{extra}")
        return cloud, misses, hits, path, boat, estimate, ellipse, label

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), blit=False)
    writer = animation.PillowWriter(fps=fps) if writer_name == "pillow" else animation.FFMpegWriter(fps=fps)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(out, writer=writer)
    plt.close(fig)
    return out


def extent_of(setup: ReplaySetup, trajectory: np.ndarray, margin_m: float = 5.0) -> tuple[float, float, float, float]:
    """The prior's box and the path, with a margin."""
    (x0, x1), (y0, y1) = setup.search.prior_x_m, setup.search.prior_y_m
    if trajectory.size:
        x0, x1 = min(x0, trajectory[:, 1].min()), max(x1, trajectory[:, 1].max())
        y0, y1 = min(y0, trajectory[:, 2].min()), max(y1, trajectory[:, 2].max())
    return (float(x0 - margin_m), float(x1 + margin_m), float(y0 - margin_m), float(y1 + margin_m))


def animate(inputs: TickInputs, setup: ReplaySetup, out: str | Path, *, title: str,
            frames: int = DEFAULT_FRAMES, fps: int = DEFAULT_FPS) -> Path:
    """Replay ``inputs`` with ``setup`` and write the animation to ``out`` (.gif or .mp4)."""
    result, kept = replay_frames(inputs, setup, frames)
    source = None if setup.truth is None else setup.truth.source_xy
    return write_animation(kept, result.log.samples, out, tau_d_gpm3=setup.search.tau_d_gpm3,
                           extent=extent_of(setup, result.log.trajectory), title=title, source_xy=source, fps=fps)


def animate_mission(folder: str | Path, out: str | Path, **options) -> Path:
    """The animation of a mission folder (``osl mission --log``)."""
    m = load_mission(folder)
    return animate(m.inputs, m.setup, out, title=m.title, **options)
