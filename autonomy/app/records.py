"""What a mission leaves behind: the measures, the logs and the pictures, and its Table 3 lines.

The logs are written as the search goes (:class:`MissionRecorder`, the runner's ``on_tick``): every
row of ``trajectory.csv``, ``samples.csv``, ``decisions.jsonl`` and ``ticks.jsonl`` (the tree's inputs,
for ``osl replay``: :mod:`autonomy.tick_inputs`) is appended and flushed on the tick that made it, so
a killed process leaves readable files; ``measures.json`` is written on every way out
(:func:`write_measures`), with the outcome and its reason.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from autonomy.field import FieldConfig
from autonomy.measures import MEASURES, TABLE3
from autonomy.search import SearchResult
from autonomy.tick_inputs import TICKS_FILE, TickInputs

PLOT_MARGIN_M = 5.0


TRAJECTORY_HEADER, SAMPLES_HEADER = "time_s,x_m,y_m", "time_s,x_m,y_m,concentration_gpm3"
_TRAJECTORY_ROW, _SAMPLE_ROW = "{:.3f},{:.3f},{:.3f}\n", "{:.4f},{:.4f},{:.4f},{:.4f}\n"


class MissionRecorder:
    """Appends the search's records to ``log_dir`` as they happen: give the search its :attr:`inputs`
    (``Search(..., inputs=recorder.inputs)``), call it as the runner's ``on_tick``
    (``recorder(log, mission)``), and :meth:`finish` with the result (the last position, and what the
    last tick added)."""

    def __init__(self, log_dir: Path) -> None:
        log_dir.mkdir(parents=True, exist_ok=True)
        self.inputs = TickInputs()
        self._trajectory = _open(log_dir / "trajectory.csv", TRAJECTORY_HEADER)
        self._samples = _open(log_dir / "samples.csv", SAMPLES_HEADER)
        self._decisions = _open(log_dir / "decisions.jsonl", None)
        self._ticks = _open(log_dir / TICKS_FILE, None)
        self._files = (self._trajectory, self._samples, self._decisions, self._ticks)
        self._written = [0, 0, 0, 0]  # trajectory rows, samples, decisions, ticks
        self._last_row: tuple | None = None

    def __call__(self, log, mission) -> None:
        self._append(log, mission, self.inputs)

    def _append(self, log, mission, inputs: TickInputs) -> None:
        rows = log.trajectory_since(self._written[0])
        for row in rows:
            self._trajectory.write(_TRAJECTORY_ROW.format(*row))
        if rows:
            self._last_row = rows[-1]
        samples = log.samples_since(self._written[1])
        for row in samples:
            self._samples.write(_SAMPLE_ROW.format(*row))
        decisions = mission.record[self._written[2]:]
        for d in decisions:
            self._decisions.write(json.dumps(d.row()) + "\n")
        ticks = inputs.write(self._ticks, self._written[3])
        self._written = [self._written[0] + len(rows), self._written[1] + len(samples),
                         self._written[2] + len(decisions), self._written[3] + ticks]
        for f in self._files:
            f.flush()

    def finish(self, result: SearchResult) -> None:
        """Write what is left (the last position, the last tick's rows) and close the files."""
        self._append(result.log, result.mission, result.inputs)
        traj = result.log.trajectory
        if traj.size and (self._last_row is None or tuple(traj[-1]) != tuple(self._last_row)):
            self._trajectory.write(_TRAJECTORY_ROW.format(*traj[-1]))
        self.close()

    def close(self) -> None:
        for f in self._files:
            f.close()


def _open(path: Path, header: str | None):
    f = path.open("w")
    if header is not None:
        f.write(header + "\n")
    f.flush()
    return f


def write_measures(log_dir: Path, measures: dict[str, Any]) -> None:
    """``measures.json``, whole or not at all (written beside and renamed)."""
    log_dir.mkdir(parents=True, exist_ok=True)
    tmp = log_dir / "measures.json.tmp"
    tmp.write_text(json.dumps(measures, indent=2, default=str) + "\n")
    tmp.replace(log_dir / "measures.json")


def save_mission(result: SearchResult, log_dir: Path, config: FieldConfig, *, title: str,
                 recorder: MissionRecorder | None = None) -> None:
    """``measures.json``, the logs (through ``recorder``, the one that wrote them during the search, or
    a new one) and the pictures."""
    from autonomy.app.plots import plot_mission

    write_measures(log_dir, result.measures)
    (recorder or MissionRecorder(log_dir)).finish(result)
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
