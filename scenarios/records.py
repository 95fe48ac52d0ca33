"""Campaign records: one JSON object per finished episode, appended as it finishes.

The file is append-only and every record is written with a single ``write`` followed by
``fsync``, so a killed campaign loses at most the episode that was being written; on the
next start :func:`load_records` drops a torn last line (and only that), and the campaign
runs just the episodes that have no record yet.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any

RECORDS_FILE = "records.jsonl"

Record = dict[str, Any]


def record_key(record: Record) -> tuple[str, str, str, int]:
    """The identity of an episode in a campaign: (scenario id, strategy, mode, run index)."""
    return (record["scenario_id"], record["strategy"], record["mode"], int(record["run_index"]))


def _clean(value: Any) -> Any:
    """JSON has no NaN/inf: store them as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def load_records(path: str | os.PathLike, *, repair: bool = False) -> list[Record]:
    """Read every complete record. A torn final line (a kill mid-write) is ignored, and cut
    from the file when ``repair`` is set; a bad line anywhere else is an error naming it."""
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    cut = data.rfind(b"\n") + 1
    body, tail = data[:cut], data[cut:]
    records: list[Record] = []
    for number, line in enumerate(body.split(b"\n")[:-1], start=1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}:{number}: not a JSON record: {exc}") from None
    if tail.strip():
        try:
            records.append(json.loads(tail))
            torn = False
        except json.JSONDecodeError:
            torn = True
        if repair:
            with path.open("r+b") as f:
                if torn:
                    f.truncate(cut)
                else:
                    f.seek(0, os.SEEK_END)
                    f.write(b"\n")
    return records


def append_record(path: str | os.PathLike, record: Record) -> None:
    """Append one record durably (single write, then fsync)."""
    line = json.dumps(_clean(record), separators=(",", ":"), sort_keys=True) + "\n"
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
        os.fsync(fd)
    finally:
        os.close(fd)


def code_revision() -> str:
    """The git revision of this checkout (with ``+dirty`` when modified), or the package version."""
    root = Path(__file__).resolve().parents[1]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        from importlib.metadata import PackageNotFoundError, version

        try:
            return f"osl-sitl {version('osl-sitl')}"
        except PackageNotFoundError:
            return "unknown"
