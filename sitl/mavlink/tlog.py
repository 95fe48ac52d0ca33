"""The MAVLink telemetry log of the SITL (``sitl.tlog``)."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import BinaryIO


class TlogWriter:
    """A MAVLink telemetry log: each record is a big-endian uint64 of UNIX microseconds
    followed by one raw MAVLink frame (the format of MAVProxy/QGroundControl ``.tlog``,
    read by ``mavlogdump.py``)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: BinaryIO | None = self.path.open("wb")
        self.records = 0

    def write(self, frame: bytes, unix_s: float) -> None:
        if self._file is None:
            return
        self._file.write(struct.pack(">Q", int(unix_s * 1e6)) + frame)
        self.records += 1

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
