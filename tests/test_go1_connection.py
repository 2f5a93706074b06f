"""Go1 UDP link on loopback: a fake robot socket sends dropped, duplicated, truncated, corrupted,
stale and malformed packets, each counted as specified; the robot-side class against our client
and against the SDK's client."""

from __future__ import annotations

import select
import socket
import struct
import time

import numpy as np
import pytest

from proprio_safe.go1.link.connection import Go1Connection, RobotSideConnection
from proprio_safe.go1.protocol.codec import LowCmdEncoder, LowStateEncoder
from proprio_safe.go1.protocol.crc import crc32
from proprio_safe.lowlevel import NUM_MOTORS, LowState, MotorCommand

WAIT_S = 2.0  # upper bound for a loopback datagram to show up; normally immediate


def make_state(tick: int, q0: float = 0.0) -> LowState:
    q = np.full(NUM_MOTORS, q0)
    return LowState(
        quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
        gyroscope=np.zeros(3),
        accelerometer=np.array([0.0, 0.0, 9.81]),
        q=q,
        dq=np.zeros(NUM_MOTORS),
        tau_est=np.zeros(NUM_MOTORS),
        foot_force=np.zeros(4),
        tick=tick,
    )


def state_bytes(tick: int, q0: float = 0.0) -> bytes:
    return bytes(LowStateEncoder().encode(make_state(tick, q0)))


@pytest.fixture()
def link():
    """A Go1Connection on loopback and a plain socket playing the robot."""
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.settimeout(WAIT_S)
    conn = Go1Connection(
        robot_ip="127.0.0.1", robot_port=robot.getsockname()[1], local_port=0, local_ip="127.0.0.1"
    )
    yield conn, robot
    conn.close()
    robot.close()


def wait_readable(conn) -> None:
    select.select([conn.fileno()], [], [], WAIT_S)


def send_all(robot: socket.socket, conn: Go1Connection, packets: list[bytes]) -> None:
    for data in packets:
        robot.sendto(data, conn.local_address)
    wait_readable(conn)


def receive(conn, n_received: int):
    """recv_latest until ``n_received`` datagrams were read; returns the non-None results."""
    results, deadline = [], time.monotonic() + WAIT_S
    while conn.counters.received < n_received and time.monotonic() < deadline:
        wait_readable(conn)
        out = conn.recv_latest()
        if out is not None:
            results.append(out)
    return results


def test_one_call_drains_the_socket_and_returns_the_newest_state(link):
    conn, robot = link
    send_all(robot, conn, [state_bytes(t, q0=t / 100) for t in (10, 12, 16, 14)])
    got = conn.recv_latest()
    assert conn.counters.received == 4 and got.tick == 16 and got.q[0] == np.float32(0.16)
    assert conn.counters.accepted == 3 and conn.counters.stale == 1  # 14 came after 16
    assert conn.recv_latest() is None and conn.latest.tick == 16 and conn.latest_tick == 16


def test_empty_socket_returns_none_without_raising(link):
    conn, _ = link
    assert conn.recv_latest() is None and conn.counters.received == 0


def test_dropped_packets_are_counted_from_tick_gaps(link):
    conn, robot = link
    send_all(robot, conn, [state_bytes(t) for t in (100, 102, 108, 109, 115)])
    receive(conn, 5)
    # step 2 ms: 102->108 misses 104, 106; 108->109 is jitter; 109->115 misses 2 (111, 113).
    assert conn.counters.lost == 4 and conn.counters.accepted == 5


def test_duplicated_and_stale_states_are_counted_and_dropped(link):
    conn, robot = link
    send_all(robot, conn, [state_bytes(50, 0.5), state_bytes(50, 0.7), state_bytes(48, 0.9)])
    receive(conn, 3)
    c = conn.counters
    assert (c.accepted, c.duplicated, c.stale) == (1, 1, 1)
    assert conn.latest.tick == 50 and conn.latest.q[0] == np.float32(0.5)


def test_truncated_corrupted_bad_head_and_bad_value_packets_are_counted(link):
    conn, robot = link
    good = state_bytes(7)
    corrupted = bytearray(good)
    corrupted[300] ^= 0x01
    bad_head = bytearray(good)
    bad_head[1] = 0xEE
    bad_level = bytearray(good)
    bad_level[2] = 0xEE
    for raw in (bad_head, bad_level):
        struct.pack_into("<I", raw, 803, crc32(raw))
    nan_q = bytearray(good)
    struct.pack_into("<f", nan_q, 76, float("nan"))
    struct.pack_into("<I", nan_q, 803, crc32(nan_q))
    packets = [good[:500], good + b"\0", b"", bytes(corrupted), bytes(bad_head)]
    packets += [bytes(bad_level), bytes(nan_q), bytes(5000), good]
    send_all(robot, conn, packets)
    results = receive(conn, len(packets))
    c = conn.counters
    assert (c.bad_length, c.crc_errors, c.bad_head, c.bad_value) == (4, 1, 2, 1)
    assert c.accepted == 1 and [s.tick for s in results] == [7]


def test_random_datagrams_never_raise_and_every_one_is_counted_once(link):
    conn, robot = link
    rng = np.random.default_rng(21)
    good = [state_bytes(t) for t in range(0, 400, 2)]
    packets = []
    for i in range(200):
        kind = rng.integers(4)
        if kind == 0:  # garbage of any length
            packets.append(rng.integers(0, 256, int(rng.integers(0, 1200)), dtype=np.uint8))
        elif kind == 1:  # a valid packet with random bytes flipped
            raw = np.frombuffer(good[i], np.uint8).copy()
            raw[rng.integers(0, 807, 3)] ^= rng.integers(1, 256, 3, dtype=np.uint8)
            packets.append(raw)
        else:  # valid, in a shuffled order (stale and duplicated ones included)
            packets.append(good[int(rng.integers(0, 200))])
    for start in range(0, len(packets), 20):  # batches small enough for the receive buffer
        send_all(robot, conn, [bytes(p) for p in packets[start : start + 20]])
        receive(conn, min(start + 20, len(packets)))
    c = conn.counters
    rejected = c.bad_length + c.bad_head + c.crc_errors + c.bad_value + c.stale + c.duplicated
    assert c.received == len(packets) and c.accepted + rejected == c.received
    assert c.accepted >= 1 and c.crc_errors >= 1 and c.bad_length >= 1


def test_tick_wraparound_is_newer_not_stale(link):
    conn, robot = link
    send_all(robot, conn, [state_bytes(2**32 - 2), state_bytes(0), state_bytes(2)])
    receive(conn, 3)
    assert conn.counters.stale == 0 and conn.counters.lost == 0 and conn.latest_tick == 2


def test_clock_restart_is_accepted_after_the_stale_run(link):
    _, robot = link
    robot_port = robot.getsockname()[1]
    with Go1Connection("127.0.0.1", robot_port, 0, local_ip="127.0.0.1", stale_resync=3) as conn:
        send_all(robot, conn, [state_bytes(t) for t in (5000, 10, 12, 14, 16, 18)])
        receive(conn, 6)
        c = conn.counters
        assert (c.stale, c.resyncs, c.accepted, conn.latest_tick) == (3, 1, 3, 18)


def test_packets_from_another_address_are_not_received(link):
    conn, _ = link
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
        stranger.bind(("127.0.0.1", 0))
        stranger.sendto(state_bytes(1), conn.local_address)
    select.select([conn.fileno()], [], [], 0.05)
    assert conn.recv_latest() is None and conn.counters.received == 0


def test_send_to_a_closed_port_counts_instead_of_raising():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        closed_port = s.getsockname()[1]
    with Go1Connection("127.0.0.1", closed_port, 0, local_ip="127.0.0.1") as conn:
        for _ in range(3):
            conn.send(MotorCommand.damping())
            select.select([conn.fileno()], [], [], 0.05)
            assert conn.recv_latest() is None
        c = conn.counters
        assert c.sent + c.send_errors == 3 and c.unreachable + c.send_errors >= 1


def test_client_and_robot_side_exchange_commands_and_states():
    with RobotSideConnection(0, local_ip="127.0.0.1") as robot:
        port = robot.local_address[1]
        with Go1Connection("127.0.0.1", port, 0, local_ip="127.0.0.1") as client:
            assert robot.send_state(make_state(1)) is False  # no peer yet
            cmd = MotorCommand.damping(kd=1.5)
            cmd.q[:] = 0.25
            assert client.send(cmd)
            select.select([robot.fileno()], [], [], WAIT_S)
            got = robot.recv_latest()
            np.testing.assert_array_equal(got.kd, 1.5)
            np.testing.assert_array_equal(got.q, 0.25)
            assert robot.peer == client.local_address
            assert robot.latest_packet().motor_cmd.mode[15] == 0x0A
            assert robot.send_state(make_state(40, q0=0.3))
            select.select([client.fileno()], [], [], WAIT_S)
            state = client.recv_latest()
            assert state.tick == 40 and state.q[3] == np.float32(0.3)
            assert client.latest_packet().tick == 40


sdk = pytest.importorskip(
    "unitree_legged_sdk.robot_interface",
    reason="the unitree-legged-sdk wheel exists for CPython 3.11 on x86_64 only",
)


def test_robot_side_serves_the_sdk_client():
    with RobotSideConnection(0, local_ip="127.0.0.1") as robot:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            client_port = s.getsockname()[1]
        udp = sdk.UDP(0xFF, client_port, "127.0.0.1", robot.local_address[1])
        low = sdk.LowCmd()
        udp.InitCmdData(low)
        for i in range(NUM_MOTORS):
            low.motorCmd[i].q, low.motorCmd[i].Kp, low.motorCmd[i].Kd = 0.1 * i, 20.0, 0.5
        udp.SetSend(low)
        udp.Send()
        select.select([robot.fileno()], [], [], WAIT_S)
        cmd = robot.recv_latest()
        np.testing.assert_array_equal(cmd.q, (0.1 * np.arange(12)).astype(np.float32))
        np.testing.assert_array_equal(cmd.kp, 20.0)
        assert robot.latest_packet().encode() == bytes(LowCmdEncoder().encode(cmd))
        assert robot.send_state(make_state(77, q0=-0.4))
        deadline, result = time.monotonic() + WAIT_S, -1
        while result == -1 and time.monotonic() < deadline:
            result = udp.Recv()
        assert result == 0
        state = sdk.LowState()
        udp.GetRecv(state)
        assert state.tick == 77 and state.motorState[11].q == np.float32(-0.4)
