"""What a mission leaves behind: the measures, the logs and the pictures, and its Table 3 lines."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from autonomy.field import FieldConfig
from autonomy.measures import MEASURES, TABLE3
from autonomy.search import SearchResult

PLOT_MARGIN_M = 5.0


def save_mission(result: SearchResult, log_dir: Path, config: FieldConfig, *, title: str) -> None:
    """``measures.json``, ``trajectory.csv``, ``samples.csv``, ``decisions.jsonl`` and the pictures."""
    from autonomy.app.plots import plot_mission

    (log_dir / "measures.json").write_text(json.dumps(result.measures, indent=2, default=str) + "\n")
    np.savetxt(log_dir / "trajectory.csv", result.log.trajectory, delimiter=",", header="time_s,x_m,y_m",
               comments="", fmt="%.3f")
    np.savetxt(log_dir / "samples.csv", result.log.samples, delimiter=",",
               header="time_s,x_m,y_m,concentration_gpm3", comments="", fmt="%.4f")
    with (log_dir / "decisions.jsonl").open("w") as f:
        for d in result.mission.record:
            f.write(json.dumps({"index": d.index, "time_s": d.time_s, "position_m": d.position_m,
                                "behaviour": str(d.behaviour), "trigger": str(d.trigger),
                                "waypoints_m": d.waypoints_m, "concentration_gpm3": d.concentration_gpm3}) + "\n")
    plot_mission(result, plot_extent(result, config), tau_d_gpm3=config.search.tau_d_gpm3,
                 uScm_per_gpm3=config.probe.uScm_per_gpm3, out_dir=log_dir, title=title)


def plot_extent(result: SearchResult, config: FieldConfig) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of the pictures: the prior's box and the path, with a margin."""
    traj = result.log.trajectory
    (x0, x1), (y0, y1) = config.search.prior_x_m, config.search.prior_y_m
    if traj.size:
        x0, x1 = min(x0, traj[:, 1].min()), max(x1, traj[:, 1].max())
        y0, y1 = min(y0, traj[:, 2].min()), max(y1, traj[:, 2].max())
    m = PLOT_MARGIN_M
    return (float(x0 - m), float(x1 + m), float(y0 - m), float(y1 + m))


def print_measures(m: dict, console) -> None:
    from rich.table import Table

    verdict = "success" if m["success"] else "failure" if m["success"] is False else "unjudged"
    table = Table(title=f"mission: {verdict} ({m['outcome']})")
    table.add_column("Metric (the paper's Table 3)")
    table.add_column("value", justify="right")
    for key in TABLE3:
        table.add_row(MEASURES[key].heading, MEASURES[key].format(m.get(key)))
    console.print(table)


def table3(measures: list[dict]) -> str:
    """The paper's Table 3 (min, mean, max over missions) as Markdown, with the success rate."""
    done = [m for m in measures if m.get("success") is not None]
    rate = 100.0 * sum(bool(m["success"]) for m in done) / max(1, len(done))
    lines = [f"{len(measures)} missions, success {rate:.0f} %", "",
             "| Metric | Min | Mean | Max |", "|---|---|---|---|"]
    for key in TABLE3:
        values = np.array([m[key] for m in measures if m.get(key) is not None], dtype=float)
        cells = [f"{f(values):.2f}" for f in (np.min, np.mean, np.max)] if values.size else ["n/a"] * 3
        lines.append(f"| {MEASURES[key].heading} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
