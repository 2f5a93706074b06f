"""Per-tick cost of the Go1 protocol layer: encode LowCmd + decode LowState + safety.

Prints median and p99 per tick in microseconds and writes them as JSON (``--json PATH``).
Sections:

* ``codec``: LowCmdEncoder.encode + LowStateDecoder.decode + PowerProtect + PositionProtect +
  NaN guard + torque guard, no sockets (the issue target is <= 50 us per tick);
* ``link``: the same through loopback UDP (Go1Connection.recv_latest + safety + send), and the
  SDK's own path for comparison (Recv, GetRecv, reading the fields, its Safety, filling the
  LowCmd, SetSend, Send), each with one state packet waiting per tick;
* ``crc``: the CRC implementations for 152 and 200 words.

Run: ``python benches/bench_codec.py --ticks 20000 --json bench_codec.json``.
"""

from __future__ import annotations

import argparse
import platform
import socket
import sys
import time
from typing import Callable

import numpy as np

from proprio_safe.go1.link.connection import Go1Connection
from proprio_safe.go1.protocol.codec import LowCmdEncoder, LowStateDecoder, LowStateEncoder
from proprio_safe.go1.protocol.crc import _TABLE_256, crc32, crc32_batch, crc32_bitwise
from proprio_safe.go1.safety.sdk import Go1Safety, TorqueGuard, check_finite_command
from proprio_safe.jsonio import write_json
from proprio_safe.lowlevel import NUM_MOTORS, LowState, MotorCommand

N_INPUTS = 64  # distinct random commands/states cycled through


def random_inputs(rng: np.random.Generator) -> tuple[list[MotorCommand], list[bytes]]:
    stand = np.tile([0.0, 0.9, -1.8], 4)
    commands, states = [], []
    encoder = LowStateEncoder()
    for tick in range(N_INPUTS):
        commands.append(
            MotorCommand(
                tau=rng.uniform(-3, 3, NUM_MOTORS),
                q=stand + rng.normal(0, 0.05, NUM_MOTORS),
                dq=rng.normal(0, 0.5, NUM_MOTORS),
                kp=np.full(NUM_MOTORS, 20.0),
                kd=np.full(NUM_MOTORS, 0.5),
            )
        )
        quat = rng.normal([1, 0, 0, 0], 0.02)
        state = LowState(
            quaternion=quat / np.linalg.norm(quat),
            gyroscope=rng.normal(0, 0.1, 3),
            accelerometer=rng.normal([0, 0, 9.81], 0.1),
            q=stand + rng.normal(0, 0.05, NUM_MOTORS),
            dq=rng.normal(0, 0.5, NUM_MOTORS),
            tau_est=rng.uniform(-3, 3, NUM_MOTORS),
            foot_force=rng.uniform(0, 300, 4),
            tick=2 * tick,
        )
        states.append(bytes(encoder.encode(state)))
    return commands, states


def summarize(samples_ns: np.ndarray) -> dict[str, float]:
    us = samples_ns / 1e3
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(us.mean()),
    }


def bench_codec(ticks: int, commands, states) -> dict[str, dict[str, float]]:
    encoder, decoder = LowCmdEncoder(), LowStateDecoder()
    safety, guard = Go1Safety(), TorqueGuard()
    parts = np.empty((ticks, 4), dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(ticks):
        cmd, data = commands[i % N_INPUTS], states[i % N_INPUTS]
        cmd.mode[:] = 0x0A
        t0 = clock()
        state = decoder.decode(data)
        t1 = clock()
        safety.power_protect(cmd, state, 1)
        safety.position_protect(cmd, state)
        t2 = clock()
        check_finite_command(cmd)
        guard.check(cmd, state)
        t3 = clock()
        encoder.encode(cmd)
        t4 = clock()
        parts[i] = (t1 - t0, t2 - t1, t3 - t2, t4 - t3)
    names = ("decode LowState", "PowerProtect + PositionProtect", "NaN + torque guards")
    out = {name: summarize(parts[:, k]) for k, name in enumerate(names)}
    out["encode LowCmd"] = summarize(parts[:, 3])
    out["tick total"] = summarize(parts.sum(axis=1))
    return out


def bench_link_ours(ticks: int, commands, states) -> dict[str, float]:
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.setblocking(False)
    conn = Go1Connection("127.0.0.1", robot.getsockname()[1], 0, local_ip="127.0.0.1")
    safety, guard = Go1Safety(), TorqueGuard()
    samples = np.empty(ticks, dtype=np.int64)
    clock, address = time.perf_counter_ns, conn.local_address
    for i in range(ticks):
        cmd = commands[i % N_INPUTS]
        cmd.mode[:] = 0x0A
        robot.sendto(with_tick(states[i % N_INPUTS], i + 1), address)
        t0 = clock()
        state = conn.recv_latest()
        if state is not None:
            safety.power_protect(cmd, state, 1)
            safety.position_protect(cmd, state)
            check_finite_command(cmd)
            guard.check(cmd, state)
        conn.send(cmd)
        samples[i] = clock() - t0
        _drain(robot)
    conn.close()
    robot.close()
    result = summarize(samples)
    result["states_accepted"] = conn.counters.accepted
    result["crc_errors"] = conn.counters.crc_errors
    return result


def bench_link_sdk(ticks: int, commands, states) -> dict[str, float] | None:
    try:
        import unitree_legged_sdk.robot_interface as sdk
    except ImportError:
        return None
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.setblocking(False)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    udp = sdk.UDP(0xFF, port, "127.0.0.1", robot.getsockname()[1])
    safety = sdk.Safety(sdk.LeggedType.Go1)
    low_cmd, low_state = sdk.LowCmd(), sdk.LowState()
    udp.InitCmdData(low_cmd)
    samples = np.empty(ticks, dtype=np.int64)
    received = 0
    clock = time.perf_counter_ns
    for i in range(ticks):
        cmd = commands[i % N_INPUTS]
        robot.sendto(with_tick(states[i % N_INPUTS], i + 1), ("127.0.0.1", port))
        t0 = clock()
        if udp.Recv() == 0:
            received += 1
            udp.GetRecv(low_state)
            # What a controller needs as arrays: IMU and per-motor q, dq, tauEst.
            motors = [low_state.motorState[k] for k in range(NUM_MOTORS)]
            np.array([[m.q, m.dq, m.tauEst] for m in motors])
            np.array(low_state.imu.quaternion + low_state.imu.gyroscope)
            safety.PowerProtect(low_cmd, low_state, 1)
            safety.PositionProtect(low_cmd, low_state, 0.087)
        for k, (q, dq, tau, kp, kd) in enumerate(
            zip(cmd.q.tolist(), cmd.dq.tolist(), cmd.tau.tolist(), cmd.kp.tolist(), cmd.kd.tolist())
        ):
            m = low_cmd.motorCmd[k]
            m.mode, m.q, m.dq, m.tau, m.Kp, m.Kd = 0x0A, q, dq, tau, kp, kd
        udp.SetSend(low_cmd)
        udp.Send()
        samples[i] = clock() - t0
        _drain(robot)
    robot.close()
    result = summarize(samples)
    result["states_accepted"] = received
    return result


def with_tick(packet: bytes, tick: int) -> bytes:
    """The state packet with another tick and its CRC redone."""
    raw = bytearray(packet)
    raw[755:759] = tick.to_bytes(4, "little")
    raw[803:807] = crc32(raw).to_bytes(4, "little")
    return bytes(raw)


def _drain(sock: socket.socket) -> None:
    try:
        while True:
            sock.recv(2048)
    except BlockingIOError:
        pass


def crc_table_loop(data: bytes, n_words: int) -> int:
    """CRC with a 256-entry table in a plain Python loop (the alternative measured here)."""
    crc = 0xFFFFFFFF
    for word in memoryview(data[: 4 * n_words]).cast("I"):
        for shift in (24, 16, 8, 0):
            crc = ((crc << 8) & 0xFFFFFFFF) ^ _TABLE_256[((crc >> 24) ^ (word >> shift)) & 0xFF]
    return crc


def time_call(fn: Callable[[], object], repeats: int) -> dict[str, float]:
    samples = np.empty(repeats, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(repeats):
        t0 = clock()
        fn()
        samples[i] = clock() - t0
    return summarize(samples)


def bench_crc(repeats: int) -> dict[str, dict[str, float]]:
    rng = np.random.default_rng(0)
    out = {}
    for length in (614, 807):
        n_words = (length >> 2) - 1
        data = rng.integers(0, 256, length, dtype=np.uint8).tobytes()
        batch = np.frombuffer(data * 1000, dtype=np.uint8).reshape(1000, length)
        expected = crc32_bitwise(data, n_words)
        if not crc32(data) == crc_table_loop(data, n_words) == expected:
            raise RuntimeError("CRC implementations disagree")
        out[f"{n_words} words: zlib bit-reflected (crc32)"] = time_call(
            lambda d=data: crc32(d), repeats
        )
        out[f"{n_words} words: numpy position tables, 1 packet"] = time_call(
            lambda b=batch[:1]: crc32_batch(b), repeats
        )
        per_packet = time_call(lambda b=batch: crc32_batch(b), max(repeats // 100, 20))
        out[f"{n_words} words: numpy position tables, per packet of 1000"] = {
            k: v / 1000 for k, v in per_packet.items()
        }
        out[f"{n_words} words: 256-entry table Python loop"] = time_call(
            lambda d=data, n=n_words: crc_table_loop(d, n), max(repeats // 50, 50)
        )
        out[f"{n_words} words: bitwise reference"] = time_call(
            lambda d=data, n=n_words: crc32_bitwise(d, n), 20
        )
    return out


def print_table(title: str, rows: dict[str, dict[str, float]]) -> None:
    print(f"\n{title}")
    print(f"  {'':58s} {'median us':>10s} {'p99 us':>10s}")
    for name, r in rows.items():
        print(f"  {name:58s} {r['median_us']:10.2f} {r['p99_us']:10.2f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20000)
    parser.add_argument("--json", type=str, default=None, help="write the results here")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    commands, states = random_inputs(np.random.default_rng(args.seed))
    bench_codec(min(args.ticks, 1000), commands, states)  # warm-up
    results: dict[str, object] = {
        "ticks": args.ticks,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "machine": platform.machine(),
        "target_us_per_tick": 50.0,
        "codec": bench_codec(args.ticks, commands, states),
        "link": {"ours (Go1Connection)": bench_link_ours(args.ticks, commands, states)},
        "crc": bench_crc(2000),
    }
    sdk_link = bench_link_sdk(args.ticks, commands, states)
    if sdk_link is not None:
        results["link"]["unitree_legged_sdk"] = sdk_link
    print(
        f"Go1 protocol layer, {args.ticks} ticks "
        f"(Python {results['python']}, numpy {np.__version__})"
    )
    print_table("codec + safety per tick (no sockets); target <= 50 us", results["codec"])
    print_table("loopback link per tick: receive + safety + send", results["link"])
    print_table("CRC", results["crc"])
    if args.json:
        write_json(args.json, results, non_finite="null")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
