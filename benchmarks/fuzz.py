"""Fuzz a running ``osl sitl``: 10^5 fuzzed MAVLink frames and 10^5 bad probe inputs.

A raw ground station on the SITL's gcs link sends the frames (``tests.support.fuzz``: random
bytes, truncated and bit-flipped frames, unknown messages, unknown commands, well-formed
messages with arguments PX4 refuses) in batches of 100; after each batch a REQUEST_MESSAGE
must be acked within MAVSDK's 0.5 s, else the batch counts as a hang (2 s without an ack).
A TCP client sends the probe inputs (binary, bad arguments, empty and unterminated lines,
a 1 MB line every 1000) in batches of 500, each followed by ``i`` that must be answered
within 2 s. Figures: crashes (the process died, or the front-end counted a handler error),
hangs, memory growth (the SITL's resident set, after the fuzz against before it), and the
median command->ack latency under fuzz against an idle baseline measured first in the same run.

Targets: 0 crashes, 0 hangs, memory growth <= 10 MB (the issue's last measurement: +1 MB).

Run: python -m benchmarks.fuzz [--frames 100000] [--sensor 100000] [--seed 8]   (a few minutes)
"""

from __future__ import annotations

import argparse
import socket
import statistics
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as ml

from scenarios.sitl_app import SitlProcess
from sitl.transports import free_port
from tests.support.fuzz import mavlink_frames, sensor_inputs
from tests.support.gcs import Gcs

TARGET_GROWTH_MB = 10.0


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def ack_s(gcs: Gcs) -> tuple[float | None, int]:
    """REQUEST_MESSAGE -> COMMAND_ACK on the wall clock, sent again every 0.5 s as MAVSDK does (a
    datagram can be lost in a full socket buffer): seconds (None after 4 tries, 2 s: a hang), tries."""
    latency, _, tries = gcs.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout_s=0.5,
                                    tries=4)
    return latency, tries


def probe_answers(probe: socket.socket, timeout_s: float = 2.0) -> bool:
    """``i`` answered within ``timeout_s`` (whatever else is in the stream)."""
    probe.sendall(b"\ri\r")
    deadline, seen = time.monotonic() + timeout_s, b""
    while time.monotonic() < deadline:
        try:
            seen = (seen + probe.recv(1 << 16))[-4096:]
        except TimeoutError:
            continue
        if b"?i,EC," in seen:
            return True
    return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--sensor", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=8)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    gcs = Gcs()
    proc = SitlProcess(["--speed", "10", "--mavlink", f"udpout://127.0.0.1:{free_port()}", "--gcs",
                        f"udpout://127.0.0.1:{gcs.port}", "--sensor-out", "tcp://127.0.0.1:0"])
    pid = proc.proc.pid
    hangs = probe_hangs = retried = 0
    try:
        if gcs.wait("HEARTBEAT", 10.0) is None:
            raise RuntimeError("no heartbeat from the SITL's gcs link")
        idle = [ack_s(gcs)[0] for _ in range(50)]
        baseline_ms = statistics.median(x for x in idle if x is not None) * 1e3
        time.sleep(2.0)
        rss_before = rss_mb(pid)
        t0 = time.monotonic()
        frames = mavlink_frames(args.frames, rng)
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        fuzzed = []
        for k in range(0, len(frames), 100):
            for frame in frames[k:k + 100]:
                raw.sendto(frame, gcs.peer)
            latency, tries = ack_s(gcs)
            retried += tries > 1
            if latency is None:
                hangs += 1
            else:
                fuzzed.append(latency)
        raw.close()
        frames_s = time.monotonic() - t0
        host, port = proc.ready["sensor"].removeprefix("tcp://").split(":")
        t0 = time.monotonic()
        with socket.create_connection((host, int(port)), timeout=5.0) as probe:
            probe.settimeout(0.05)
            inputs = sensor_inputs(args.sensor, rng)
            for k in range(0, len(inputs), 500):
                probe.sendall(b"".join(inputs[k:k + 500]))
                if not probe_answers(probe):
                    probe_hangs += 1
        sensor_s = time.monotonic() - t0
        time.sleep(2.0)
        rss_after = rss_mb(pid)
        alive = proc.proc.poll() is None
    finally:
        code = proc.stop()
        gcs.sock.close()
    done = proc.done or {}
    errors = done.get("mavlink_errors", -1)
    crashes = int(not alive) + int(code != 0) + (errors if errors > 0 else 0) + int(not done)
    growth = rss_after - rss_before
    fuzz_ms = statistics.median(fuzzed) * 1e3 if fuzzed else float("nan")
    print(f"MAVLink: {len(frames)} fuzzed frames in {frames_s:.1f} s wall, {len(frames) // 100} batches; "
          f"the SITL counted {done.get('mavlink_bad_frames', '?')} bad frames, {errors} handler errors")
    print(f"  frames the SITL parsed: {done.get('mavlink_frames', '?')}; hangs (no ack within 2 s after a batch, "
          f"4 tries): {hangs}; batches whose command had to be sent again: {retried}")
    print(f"  command -> ack median under fuzz {fuzz_ms:.2f} ms, idle baseline {baseline_ms:.2f} ms "
          f"(ratio {fuzz_ms / baseline_ms:.2f})")
    print(f"probe: {len(inputs)} bad inputs ({sum(len(i) for i in inputs) / 1e6:.1f} MB) in {sensor_s:.1f} s wall; "
          f"batches without an answer to 'i' within 2 s: {probe_hangs}")
    print(f"memory (SITL resident set): {rss_before:.1f} MB before, {rss_after:.1f} MB after: "
          f"growth {growth:+.1f} MB (ratio {rss_after / rss_before:.3f})")
    print(f"process: exit code {code}, alive through the fuzz: {alive}; crashes {crashes}")
    ok = crashes == 0 and hangs == 0 and probe_hangs == 0 and growth <= TARGET_GROWTH_MB
    print(f"target (0 crashes, 0 hangs, growth <= {TARGET_GROWTH_MB:g} MB): {'MET' if ok else 'MISSED'}")


if __name__ == "__main__":
    main()
