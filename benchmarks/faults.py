"""SITL missions under faults: N seeds x faults on mondego at 10x, and the issue-14 targets' verdicts.

Each mission is ``osl mission`` against ``osl sitl`` with the SITL's fault options
(``tests.support.fault_mission``: the mission first, the SITL once it connects, so that a fault
scheduled at sim time T falls T - ~5 s into the search). Per fault: missions, successes, aborts
(the mission ended on an error or a lost link, or its process failed), missions whose search
resumed after an outage, entries into the exclusion circle (the SITL's ``truth.csv``), missions with
a missing file, and the readings the SITL's probe sent during the search (its ``probe.csv``) against
the rows of the mission's ``samples.csv``, with the missions whose samples are not those readings,
value for value (give or take one at each end of the search: ``tests.support.fault_mission.check_readings``).

Targets (10 seeds each): with 20 % loss at least as many successes as without loss on the same seeds
minus one, 0 aborts; with a 5 s outage every mission finishes with the search resumed; 0 entries
into the exclusion circle; 0 missions with a missing file; readings kept = readings sent (0 unmatched).

Run: python -m benchmarks.faults [--seeds 10] [--faults none,loss20,outage5] [--cap-s 1800] [--out DIR]
(each mission takes up to cap/10 s of wall time plus ~30 s to start: run it with nohup.)
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from scenarios import catalog
from tests.support.fault_mission import FAULTS, run_fault_mission

FINISHED = ("time_cap", "distance_cap", "reached_exclusion", "passed_over", "declared", "tree_failed")


def summarise(runs: list) -> dict:
    scenario = catalog.load_scenario("mondego")
    row = {"missions": len(runs), "success": 0, "aborts": 0, "resumed": 0, "exclusion_entries": 0,
           "missing_files": 0, "sent": 0, "kept": 0, "unmatched": 0, "outcomes": {}}
    for r in runs:
        m = r.measures
        outcome = m.get("outcome", "none")
        row["outcomes"][outcome] = row["outcomes"].get(outcome, 0) + 1
        row["success"] += bool(m.get("success"))
        row["aborts"] += outcome not in FINISHED or r.exit_code not in (0, 1)
        row["resumed"] += m.get("link_outages_resumed", 0) >= 1
        row["missing_files"] += bool(r.missing_files)
        try:
            row["exclusion_entries"] += r.closest_to_exclusion_m(scenario) <= 0.0
            check = r.readings_check()
        except (OSError, KeyError, ValueError):
            row["missing_files"] += not r.missing_files  # truth.csv, probe.csv or samples.csv unreadable
            continue
        row["sent"] += check.sent
        row["kept"] += check.kept
        row["unmatched"] += not check.ok
    return row


def verdicts(rows: dict[str, dict]) -> list[tuple[str, bool | None]]:
    out: list[tuple[str, bool | None]] = []
    none, loss, outage = rows.get("none"), rows.get("loss20"), rows.get("outage5")
    if none and loss:
        out.append((f"20 % loss: {loss['success']} successes >= {none['success']} - 1 without loss, "
                    f"{loss['aborts']} aborts", loss["success"] >= none["success"] - 1 and loss["aborts"] == 0))
    if outage:
        out.append((f"5 s outage: {outage['missions'] - outage['aborts']}/{outage['missions']} finished, "
                    f"{outage['resumed']} resumed", outage["aborts"] == 0 and outage["resumed"] == outage["missions"]))
    entries = sum(r["exclusion_entries"] for r in rows.values())
    missing = sum(r["missing_files"] for r in rows.values())
    sent, kept = sum(r["sent"] for r in rows.values()), sum(r["kept"] for r in rows.values())
    unmatched = sum(r["unmatched"] for r in rows.values())
    out.append((f"{entries} entries into the exclusion circle", entries == 0))
    out.append((f"{missing} missions with a missing file", missing == 0))
    out.append((f"readings kept {kept} of {sent} sent during the searches, {unmatched} missions unmatched",
                unmatched == 0))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--faults", default="none,loss20,outage5", help=f"comma list of {', '.join(FAULTS)}")
    p.add_argument("--cap-s", type=float, default=1800.0, help="the missions' time cap (mission s)")
    p.add_argument("--fault-at-s", type=float, default=60.0, help="sim time the scheduled faults start")
    p.add_argument("--out", help="keep every mission's files here (default: a temporary folder)")
    args = p.parse_args(argv)
    faults = [f.strip() for f in args.faults.split(",") if f.strip()]
    unknown = [f for f in faults if f not in FAULTS]
    if unknown:
        p.error(f"unknown faults {unknown}; known: {', '.join(FAULTS)}")
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="osl-faults-"))
    t0 = time.monotonic()
    rows: dict[str, dict] = {}
    for fault in faults:
        runs = []
        for seed in range(args.seeds):
            run = run_fault_mission(root / fault / f"seed{seed}", fault, seed, time_cap_s=args.cap_s,
                                    fault_at_s=args.fault_at_s, timeout_s=args.cap_s / 10 + 240)
            runs.append(run)
            print(f"{fault} seed {seed}: {run.measures.get('outcome')} exit {run.exit_code} "
                  f"success {run.measures.get('success')}", flush=True)
        rows[fault] = summarise(runs)
    print(f"\n{args.seeds} seeds, cap {args.cap_s:g} s, faults from sim {args.fault_at_s:g} s, "
          f"{time.monotonic() - t0:.0f} s wall; files in {root}\n")
    print("| fault | missions | success | aborts | resumed | exclusion entries | missing files | "
          "readings kept / sent | unmatched | outcomes |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for fault, r in rows.items():
        print(f"| {fault} | {r['missions']} | {r['success']} | {r['aborts']} | {r['resumed']} | "
              f"{r['exclusion_entries']} | {r['missing_files']} | {r['kept']} / {r['sent']} | {r['unmatched']} | "
              f"{json.dumps(r['outcomes'])} |")
    print()
    results = verdicts(rows)
    for text, ok in results:
        print(f"target: {text}: {'met' if ok else 'NOT met'}")
    return 0 if all(ok for _, ok in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
