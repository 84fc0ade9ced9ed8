"""CAN driver throughput on python-can's virtual bus, and the DBC schedule's bus load.

Measures, on one core:
- tx: frames/s the host encodes (cantools, with range clamping) and sends through the bus layer;
- rx: frames/s the bus layer receives and the codec decodes (with range checks);
- backend_rx: frames/s CanBackend.poll() takes in (receive, decode, board bookkeeping);
and computes the bus load of the DBC's cyclic schedule at its bit rate (worst-case bit stuffing
and none). Target: >= 5,000 frames/s each way. Prints ONE JSON object.

    .venv/bin/python bench/can_throughput.py [--frames 20000]
"""

from __future__ import annotations

import argparse
import json
import time
import uuid

import can

from crawler_hw_bridge.backend import CanBackend
from crawler_hw_bridge.bus import CanBus
from crawler_hw_bridge.busload import bus_load, schedule
from crawler_hw_bridge.codec import Codec
from crawler_hw_bridge.config import CanConfig

TARGET_FPS = 5000.0


def _frames(codec: Codec) -> list[tuple[str, str, dict]]:
    """A mix of the frames each side sends: host setpoints, board feedback."""
    zero = {
        "DriveCmd": {"VelLeft": 4.0, "VelRight": 4.0, "TorqueFfLeft": 0.1, "TorqueFfRight": 0.1},
        "RollCmd": {"Vel": 0.5, "TorqueFf": 0.0},
        "SeaCmd": {"Torque": 0.37},
        "DriveEncoder": {"PosLeft": 12.3, "PosRight": 12.4},
        "DriveVelCurrent": {
            "VelLeft": 4.0,
            "VelRight": 4.0,
            "CurrentLeft": 0.2,
            "CurrentRight": 0.21,
        },
        "RollFeedback": {"Pos": 0.1, "Vel": 0.0, "Current": 0.01},
        "SeaMotorFeedback": {"Pos": 0.8, "Vel": 0.0, "Current": 0.08},
        "JointEncoder": {"Pos": 0.43, "Vel": 0.0},
    }
    return [(b, k, v) for b in codec.boards for k, v in zero.items() if codec.has(b, k)]


def bench_tx(codec: Codec, n: int) -> float:
    channel = f"bench-{uuid.uuid4().hex}"
    sink = can.Bus(interface="virtual", channel=channel)
    bus = CanBus(lambda: can.Bus(interface="virtual", channel=channel), time.monotonic)
    bus.open()
    host = [f for f in _frames(codec) if f[1].endswith("Cmd")]
    start = time.perf_counter()
    for i in range(n):
        board, kind, values = host[i % len(host)]
        encoded = codec.encode(board, kind, values)
        bus.send(encoded.arbitration_id, encoded.data)
    elapsed = time.perf_counter() - start
    bus.close()
    sink.shutdown()
    return n / elapsed


def _fill(channel: str, codec: Codec, n: int) -> None:
    source = can.Bus(interface="virtual", channel=channel)
    feedback = [f for f in _frames(codec) if not f[1].endswith("Cmd")]
    for i in range(n):
        board, kind, values = feedback[i % len(feedback)]
        e = codec.encode(board, kind, values)
        source.send(can.Message(arbitration_id=e.arbitration_id, data=e.data, is_extended_id=False))
    source.shutdown()


def bench_rx(codec: Codec, n: int) -> float:
    channel = f"bench-{uuid.uuid4().hex}"
    bus = CanBus(lambda: can.Bus(interface="virtual", channel=channel), time.monotonic)
    bus.open()
    _fill(channel, codec, n)
    start = time.perf_counter()
    got = 0
    while got < n:
        for msg in bus.receive():
            if codec.decode(msg.arbitration_id, msg.data) is not None:
                got += 1
    elapsed = time.perf_counter() - start
    bus.close()
    return n / elapsed


def bench_backend_rx(n: int) -> float:
    channel = f"bench-{uuid.uuid4().hex}"
    backend = CanBackend(CanConfig.from_params({"interface": "virtual", "channel": channel}))
    backend.start()
    _fill(channel, backend.codec, n)
    start = time.perf_counter()
    while backend.codec.stats.decoded < n:  # one poll takes at most 10,000 frames
        backend.poll()
    elapsed = time.perf_counter() - start
    backend.stop()
    return n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20_000)
    args = parser.parse_args()
    codec = Codec.from_file()
    tx = max(bench_tx(codec, args.frames) for _ in range(3))
    rx = max(bench_rx(codec, args.frames) for _ in range(3))
    backend_rx = max(bench_backend_rx(args.frames) for _ in range(3))
    lines = schedule(codec)
    print(
        json.dumps(
            {
                "frames": args.frames,
                "tx_encode_send_fps": round(tx),
                "rx_receive_decode_fps": round(rx),
                "backend_poll_fps": round(backend_rx),
                "target_fps": TARGET_FPS,
                "meets_target": tx >= TARGET_FPS and rx >= TARGET_FPS,
                "bitrate_bps": codec.bitrate,
                "schedule_frames_per_s": round(sum(line.rate_hz for line in lines)),
                "bus_load_worst_case": round(bus_load(lines, codec.bitrate), 4),
                "bus_load_no_stuffing": round(bus_load(schedule(codec, False), codec.bitrate), 4),
                "bus_load_budget": 0.70,
            }
        )
    )


if __name__ == "__main__":
    main()
