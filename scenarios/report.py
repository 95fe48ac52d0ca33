"""The paper's tables and figures from campaign records (Markdown + PNG).

Table 2 of the paper gives, per strategy, the success rate as mean +- std over the scenarios'
success rates, and total search time, travelled distance and distance ratio as mean +- std
over episodes. The distance ratio (travelled distance / straight-line distance from the
first detection to the source) exists only for episodes with a detection; the others are left
out of that column and counted.

Run *i* of every strategy meets the same world (``EpisodeSeed``), so two strategies are also compared
run by run (:func:`paired_comparison`): the runs only one of them succeeded in, with an exact sign test
on those, and the mean difference in travelled distance with its standard error. That is what says
whether "B succeeds more often than A" or "B travels 20 % less" is a difference or a draw.
"""

from __future__ import annotations

import math
import os
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from autonomy.measures import MEASURES, TABLE2
from scenarios.records import RECORDS_FILE, Record, load_records

METRICS: tuple[tuple[str, str], ...] = tuple((key, MEASURES[key].heading) for key in TABLE2)
STRATEGY_LETTERS = {"fast_cognitive": "F", "hybrid": "H", "silkworm": "S", "infotaxis": "I", "weighted": "W"}


@dataclass(frozen=True)
class Stat:
    mean: float
    std: float
    n: int

    def __str__(self) -> str:
        return "n/a" if self.n == 0 else f"{self.mean:.2f} ± {self.std:.2f}"


def stat(values: Sequence[float | None]) -> Stat:
    """Mean and sample std (ddof=1, 0 for one value) of the finite values."""
    finite = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if finite.size == 0:
        return Stat(math.nan, math.nan, 0)
    std = float(finite.std(ddof=1)) if finite.size > 1 else 0.0
    return Stat(float(finite.mean()), std, int(finite.size))


def _group(records: Sequence[Record], *keys: str) -> dict[tuple, list[Record]]:
    groups: dict[tuple, list[Record]] = defaultdict(list)
    for r in records:
        groups[tuple(r[k] for k in keys)].append(r)
    return dict(sorted(groups.items()))


def success_rate(records: Sequence[Record]) -> float:
    return 100.0 * sum(bool(r["success"]) for r in records) / len(records)


def table2(records: Sequence[Record]) -> dict[str, dict[str, Stat]]:
    """Per strategy: the paper's Table 2 rows."""
    out: dict[str, dict[str, Stat]] = {}
    for (strategy,), rs in _group(records, "strategy").items():
        per_scenario = [success_rate(g) for g in _group(rs, "scenario_id").values()]
        row = {"Success Rate (%)": stat(per_scenario)}
        for key, label in METRICS:
            row[label] = stat([r.get(key) for r in rs])
        out[strategy] = row
    return out


def per_scenario_table(records: Sequence[Record]) -> dict[tuple[str, str], dict[str, object]]:
    """Per (scenario, strategy): success rate and mean +- std of each metric."""
    out = {}
    for (scenario, strategy), rs in _group(records, "scenario_id", "strategy").items():
        row: dict[str, object] = {"runs": len(rs), "Success Rate (%)": f"{success_rate(rs):.1f}"}
        for key, label in METRICS:
            row[label] = stat([r.get(key) for r in rs])
        out[(scenario, strategy)] = row
    return out


OUTCOMES: tuple[tuple[str, str], ...] = (
    ("declared_right", "Declared within the radius"),
    ("declared_wrong", "Declared wrong (mean distance, m)"),
    ("passed_over", "Passed over"),
    ("reached_exclusion", "Reached the exclusion circle"),
    ("time_cap", "Time cap"),
    ("distance_cap", "Distance cap"),
    ("tree_failed", "Tree failed"),
)
"""How an episode can end, as the outcome split's columns (a declaration split by its success)."""


def outcome_of(record: Record) -> str:
    """The outcome split's key of one record: its outcome, a declaration split into right and wrong."""
    outcome = record["outcome"]
    if outcome == "declared":
        return "declared_right" if record["success"] else "declared_wrong"
    if outcome not in dict(OUTCOMES):
        raise ValueError(f"record {record.get('run_index')}: unknown outcome {outcome!r}")
    return outcome


def outcome_split(records: Sequence[Record]) -> dict[tuple[str, str], dict[str, str]]:
    """Per (scenario, strategy): how many episodes ended each way; wrong declarations also give their
    mean distance from the source (the localisation error)."""
    out = {}
    for key, rs in _group(records, "scenario_id", "strategy").items():
        by: dict[str, list[Record]] = defaultdict(list)
        for r in rs:
            by[outcome_of(r)].append(r)
        row = {name: str(len(by[name])) for name, _ in OUTCOMES}
        wrong = [r.get("localisation_error_m") for r in by["declared_wrong"]]
        if wrong:
            row["declared_wrong"] += f" ({stat(wrong).mean:.1f})"
        out[key] = row
    return out


@dataclass(frozen=True)
class Paired:
    """Two strategies over the runs both flew (the same worlds): A's and B's successes among them, the
    runs only one succeeded in, the exact two-sided sign test on those (p = 1 when there are none), and B's
    travelled distance minus A's, per run, as mean and standard error, and as a fraction of A's mean."""
    runs: int
    a_successes: int
    b_successes: int
    only_a: int
    only_b: int
    sign_test_p: float
    distance_diff: Stat
    a_distance_mean: float

    def distance_diff_text(self) -> str:
        d = self.distance_diff
        se = d.std / math.sqrt(d.n) if d.n > 1 else math.nan
        pct = 100.0 * d.mean / self.a_distance_mean
        return f"{d.mean:+.1f} ± {se:.1f} ({pct:+.1f} ± {100.0 * se / self.a_distance_mean:.1f} %)"


def _paired_key(record: Record) -> tuple:
    seed = record.get("seed") or {}
    return record["scenario_id"], seed.get("campaign_seed"), record["run_index"]


def paired(a_records: Sequence[Record], b_records: Sequence[Record]) -> Paired | None:
    """:class:`Paired` of strategy A's and B's records over the (scenario, campaign seed, run) both have; None
    if they share none."""
    a_by = {_paired_key(r): r for r in a_records}
    pairs = [(a_by[k], r) for r in b_records if (k := _paired_key(r)) in a_by]
    if not pairs:
        return None
    only_a = sum(bool(a["success"]) and not b["success"] for a, b in pairs)
    only_b = sum(bool(b["success"]) and not a["success"] for a, b in pairs)
    p = binomtest(only_b, only_a + only_b, 0.5).pvalue if only_a + only_b else 1.0
    return Paired(runs=len(pairs), a_successes=sum(bool(a["success"]) for a, _ in pairs),
                  b_successes=sum(bool(b["success"]) for _, b in pairs), only_a=only_a, only_b=only_b,
                  sign_test_p=float(p),
                  distance_diff=stat([b["travelled_distance_m"] - a["travelled_distance_m"] for a, b in pairs]),
                  a_distance_mean=float(np.mean([a["travelled_distance_m"] for a, _ in pairs])))


def paired_comparison(records: Sequence[Record]) -> dict[tuple[str, str, str], Paired]:
    """Per pair of strategies (A before B in name order) and per scenario, then over all scenarios
    (``"all"``): :func:`paired`."""
    by_strategy = _group(records, "strategy")
    names = [name for (name,) in by_strategy]
    out: dict[tuple[str, str, str], Paired] = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ra, rb = by_strategy[(a,)], by_strategy[(b,)]
            scenarios = sorted({r["scenario_id"] for r in ra} & {r["scenario_id"] for r in rb})
            for scenario in [*scenarios, "all"]:
                result = paired([r for r in ra if scenario in ("all", r["scenario_id"])],
                                [r for r in rb if scenario in ("all", r["scenario_id"])])
                if result is not None:
                    out[(a, b, scenario)] = result
    return out


def _markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def render_markdown(records: Sequence[Record], images: Sequence[str] = ()) -> str:
    t2 = table2(records)
    strategies = list(t2)
    labels = list(next(iter(t2.values())))
    parts = ["# Campaign report", "",
             f"{len(records)} episodes; revision(s): {', '.join(sorted({str(r.get('revision')) for r in records}))}.",
             "", "## Summary (the paper's Table 2: mean ± std)", "",
             _markdown_table(["Metric", *[STRATEGY_LETTERS.get(s, s) for s in strategies]],
                             [[label, *[t2[s][label] for s in strategies]] for label in labels]),
             "", "Success rate: mean ± std over scenarios; the other rows over episodes "
             "(distance ratio over episodes with a detection).", "", "## Per scenario", ""]
    per = per_scenario_table(records)
    header = ["Scenario", "Strategy", "Runs", "Success Rate (%)", *[label for _, label in METRICS]]
    parts.append(_markdown_table(header, [[sc, st, *row.values()] for (sc, st), row in per.items()]))
    parts += ["", "## How the episodes ended", ""]
    split = outcome_split(records)
    parts.append(_markdown_table(["Scenario", "Strategy", *[label for _, label in OUTCOMES]],
                                 [[sc, st, *row.values()] for (sc, st), row in split.items()]))
    comparison = paired_comparison(records)
    if comparison:
        parts += ["", "## Paired by run", "",
                  "Each pair of strategies over the runs both flew (run *i* meets the same world): the runs only "
                  "one of them succeeded in, the exact sign test on those (two-sided), and B's travelled distance "
                  "minus A's, mean ± standard error over the runs (m, and % of A's mean).", ""]
        parts.append(_markdown_table(
            ["A", "B", "Scenario", "Runs", "A succeeded", "B succeeded", "Only A", "Only B", "Sign test p",
             "Distance B − A (m, %)"],
            [[STRATEGY_LETTERS.get(a, a), STRATEGY_LETTERS.get(b, b), sc, c.runs, c.a_successes, c.b_successes,
              c.only_a, c.only_b, f"{c.sign_test_p:.3g}", c.distance_diff_text()]
             for (a, b, sc), c in comparison.items()]))
    parts.append("")
    for image in images:
        parts += [f"![{Path(image).stem}]({Path(image).name})", ""]
    return "\n".join(parts)


def plot_figures(records: Sequence[Record], out_dir: Path) -> list[Path]:
    """Success bars, box plots of time/distance/ratio, and representative trajectories."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = _group(records, "scenario_id", "strategy")
    scenarios = sorted({k[0] for k in groups})
    strategies = sorted({k[1] for k in groups})
    width = 0.8 / len(strategies)
    paths = []

    fig, axes = plt.subplots(1, 4, figsize=(18, 4))
    x = np.arange(len(scenarios))
    for i, st in enumerate(strategies):
        rates = [success_rate(groups[(sc, st)]) if (sc, st) in groups else 0 for sc in scenarios]
        axes[0].bar(x + i * width, rates, width, label=st)
    axes[0].set(xticks=x + width * (len(strategies) - 1) / 2, xticklabels=scenarios, ylabel="success (%)",
                ylim=(0, 105), title="(a) success rate")
    axes[0].legend(fontsize=8)
    for ax, (key, label), tag in zip(axes[1:], METRICS, "bcd", strict=True):
        data, ticks = [], []
        for sc in scenarios:
            for st in strategies:
                values = [r.get(key) for r in groups.get((sc, st), [])]
                data.append([v for v in values if v is not None and math.isfinite(v)] or [math.nan])
                ticks.append(f"{sc}\n{STRATEGY_LETTERS.get(st, st)}")
        ax.boxplot(data, tick_labels=ticks)
        ax.set(title=f"({tag}) {label}")
        ax.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    paths.append(out_dir / "statistics.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(len(strategies), len(scenarios), figsize=(5 * len(scenarios), 3.4 * len(strategies)),
                             squeeze=False)
    for i, st in enumerate(strategies):
        for j, sc in enumerate(scenarios):
            ax = axes[i][j]
            rep = representative(groups.get((sc, st), []))
            ax.set(title=f"{sc} {STRATEGY_LETTERS.get(st, st)}", aspect="equal")
            if rep is None:
                continue
            traj = np.asarray(rep.get("trajectory") or [[0, *rep["start_xy"]]], dtype=float)
            ax.plot(traj[:, 1], traj[:, 2], lw=1)
            ax.plot(*rep["start_xy"], "go", label="start")
            ax.plot(*rep["source_xy"], "r*", ms=12, label="source")
            if rep.get("estimate_xy"):
                ax.plot(*rep["estimate_xy"], "kx", label="estimate")
            ax.set_xlabel(f"run {rep['run_index']}: {rep['travelled_distance_m']:.0f} m, "
                          f"{'success' if rep['success'] else 'failure'}", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    paths.append(out_dir / "trajectories.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def representative(records: Sequence[Record]) -> Record | None:
    """The successful run with the median travelled distance (any run if none succeeded)."""
    pool = [r for r in records if r["success"]] or list(records)
    if not pool:
        return None
    pool = sorted(pool, key=lambda r: (r["travelled_distance_m"], r["run_index"]))
    return pool[(len(pool) - 1) // 2]


def write_report(results_dir: str | os.PathLike, *, plots: bool = True) -> Path:
    """Write ``report.md`` (and PNGs) into the results folder; return the Markdown path."""
    folder = Path(results_dir)
    records = load_records(folder / RECORDS_FILE)
    if not records:
        raise ValueError(f"{folder / RECORDS_FILE}: no records to report on")
    images = plot_figures(records, folder) if plots else []
    path = folder / "report.md"
    path.write_text(render_markdown(records, [str(p) for p in images]))
    return path
