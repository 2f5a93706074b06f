"""The MuJoCo-backed Go1 emulator on loopback: driven by the official unitree_legged_sdk client
(commands applied, states answered, tick, IMU, scripted remote bytes), by our client (damping
before the first command and after a timeout), and fed bad datagrams (counted, not applied)."""

from __future__ import annotations

import select
import socket
import struct
import time

import numpy as np
import pytest

from proprio_safe.go1.emulator.server import (
    SOURCE_COMMAND,
    SOURCE_IDLE,
    SOURCE_TIMEOUT,
    Go1Emulator,
)
from proprio_safe.go1.link.connection import Go1Connection
from proprio_safe.go1.logs.log import read_log
from proprio_safe.go1.protocol.codec import LowCmdEncoder
from proprio_safe.go1.protocol.crc import crc32
from proprio_safe.go1.protocol.remote import WirelessRemote, decode_wireless_remote
from proprio_safe.go1.runner.standup import STAND_Q
from proprio_safe.lowlevel import MODE_DAMPING, MODE_SERVO, NUM_MOTORS, MotorCommand

WAIT_S = 2.0  # upper bound for a loopback reply; normally immediate

sdk = pytest.importorskip(
    "unitree_legged_sdk.robot_interface",
    reason="the unitree-legged-sdk wheel exists for CPython 3.11 on x86_64 only",
)


#: Local port 0: the SDK binds a free ephemeral port (no race with other processes for a
#: port picked in advance); the emulator answers wherever the commands come from.
ANY_PORT = 0


def sdk_exchange(udp, low_cmd, low_state) -> None:
    """SDK client: send one LowCmd, wait for the LowState answer."""
    udp.SetSend(low_cmd)
    udp.Send()
    deadline = time.monotonic() + WAIT_S
    while udp.Recv() != 0:
        if time.monotonic() > deadline:
            raise AssertionError("no LowState from the emulator within 2 s")
        time.sleep(0.0001)
    udp.GetRecv(low_state)


def pd_toward_stand(udp, q_start: np.ndarray, u: float):
    """A SDK LowCmd: joint PD toward the stand pose, fraction ``u`` of the way from q_start."""
    low = sdk.LowCmd()
    udp.InitCmdData(low)
    target = q_start + min(u, 1.0) * (STAND_Q - q_start)
    for i in range(NUM_MOTORS):
        m = low.motorCmd[i]
        m.q, m.dq, m.tau, m.Kp, m.Kd = float(target[i]), 0.0, 0.0, 60.0, 3.0
    return low


def test_sdk_client_drives_the_emulator_from_lying_to_standing():
    steps = 900  # 1.8 s of lock-step ticks: 1.5 s interpolation, then hold
    with Go1Emulator(port=0, realtime=False) as emu:
        udp = sdk.UDP(0xFF, ANY_PORT, "127.0.0.1", emu.port)
        state = sdk.LowState()
        q_start = emu.latest_state.q
        h_start = emu.truth().base_height_above_terrain
        ticks, quat_norms = [], []
        for k in range(steps):
            sdk_exchange(udp, pd_toward_stand(udp, q_start, k / 750), state)
            ticks.append(state.tick)
            quat_norms.append(np.linalg.norm(state.imu.quaternion))
        q_end = np.array([state.motorState[i].q for i in range(NUM_MOTORS)])
        truth = emu.truth()
        # The emulator thread counts a state after handing it to the socket: the SDK may have
        # received the last one before the counter moves.
        wait_until(lambda: emu.states_sent == steps, "the emulator to count its last state")
        assert emu.commands_received == steps and emu.history_length == steps
        assert emu.sim_ticks == steps and emu.states_sent == steps
        np.testing.assert_allclose(emu.last_command.kp, 60.0)
        np.testing.assert_array_equal(emu.command_history()["mode"], MODE_SERVO)
    assert np.abs(q_start - STAND_Q).max() > 0.8  # started far from the target
    assert np.abs(q_end - STAND_Q).max() < 0.15  # the joints went there (PD sag only)
    assert h_start < 0.1 and truth.base_height_above_terrain > 0.22
    assert ticks == [2 * (k + 1) for k in range(steps)]  # ms, one 2 ms tick per command
    np.testing.assert_allclose(quat_norms, 1.0, atol=1e-6)
    assert abs(state.imu.accelerometer[2] - 9.81) < 1.0  # standing still: gravity on z


def test_scripted_remote_bytes_arrive_in_the_sdk_wireless_remote():
    remote = WirelessRemote.with_buttons("A", "start", lx=0.5, ly=-0.25, rx=1.0)
    with Go1Emulator(port=0, realtime=False) as emu:
        udp = sdk.UDP(0xFF, ANY_PORT, "127.0.0.1", emu.port)
        low, state = sdk.LowCmd(), sdk.LowState()
        udp.InitCmdData(low)
        sdk_exchange(udp, low, state)
        assert bytes(state.wirelessRemote) == bytes(40)  # nothing scripted yet
        emu.set_remote(remote)
        sdk_exchange(udp, low, state)
    got = decode_wireless_remote(bytes(state.wirelessRemote))
    assert bytes(state.wirelessRemote) == remote.encode()
    assert got.pressed_buttons == ("start", "A") and (got.lx, got.ly, got.rx) == (0.5, -0.25, 1.0)


def wait_until(predicate, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.002)


def test_realtime_emulator_damps_before_a_command_holds_it_and_damps_after_the_timeout():
    with Go1Emulator(port=0, pose="stand", command_timeout_s=0.05) as emu:
        wait_until(lambda: emu.sim_ticks > 5, "the emulator to step")
        assert emu.command_source == SOURCE_IDLE and emu.states_sent == 0  # no peer yet
        with Go1Connection("127.0.0.1", emu.port, 0, local_ip="127.0.0.1") as conn:
            cmd = MotorCommand.zeros()
            cmd.q[:], cmd.kp[:], cmd.kd[:] = STAND_Q, 60.0, 3.0
            conn.send(cmd)
            wait_until(lambda: emu.command_source == SOURCE_COMMAND, "the command to apply")
            ticks: list[int] = []
            deadline = time.monotonic() + WAIT_S
            while len(ticks) < 5 and time.monotonic() < deadline:
                select.select([conn.fileno()], [], [], WAIT_S)
                state = conn.recv_latest()
                if state is not None:
                    ticks.append(state.tick)
            assert len(ticks) == 5 and ticks == sorted(set(ticks))  # new states keep coming
            wait_until(lambda: emu.command_source == SOURCE_TIMEOUT, "the command timeout")
        assert emu.commands_received == 1


def test_bad_datagrams_are_counted_and_never_applied():
    good = bytes(LowCmdEncoder().encode(MotorCommand.damping(1.5)))
    bad_crc = bytearray(good)
    bad_crc[30] ^= 0xFF
    bad_mode_bytes = bytearray(good)
    bad_mode_bytes[22 + 4 * 27] = 0x08  # motor 4 mode: overheat is a state, not a command mode
    struct.pack_into("<I", bad_mode_bytes, 610, crc32(bad_mode_bytes))  # a valid CRC
    with Go1Emulator(port=0, realtime=False) as emu, socket.socket(
        socket.AF_INET, socket.SOCK_DGRAM
    ) as client:
        client.bind(("127.0.0.1", 0))
        for data in (good[:-1], bytes(bad_crc), b"\xfe\xef" + good[2:300], bytes(bad_mode_bytes)):
            client.sendto(data, emu.address)
        c = emu.counters
        wait_until(lambda: c.bad_length + c.crc_errors + c.bad_value == 4, "four rejections")
        assert (c.bad_length, c.crc_errors, c.bad_value) == (2, 1, 1)
        assert emu.sim_ticks == 0 and emu.commands_received == 0
        client.sendto(good, emu.address)
        select.select([client], [], [], WAIT_S)
        reply = client.recv(2048)
        assert len(reply) == 807 and emu.sim_ticks == 1 and emu.commands_received == 1
        np.testing.assert_array_equal(emu.last_command.kd, 1.5)
        assert emu.last_command.mode.tolist() == [MODE_SERVO] * NUM_MOTORS


def test_emulator_log_has_one_record_per_tick_with_the_applied_command(tmp_path):
    path = tmp_path / "emu.log"
    with Go1Emulator(port=0, realtime=False, log=path) as emu, Go1Connection(
        "127.0.0.1", emu.port, 0, local_ip="127.0.0.1"
    ) as conn:
        damping = MotorCommand.damping(0.75)
        damping.mode[:] = MODE_DAMPING
        for _ in range(30):
            conn.send(damping)
            select.select([conn.fileno()], [], [], WAIT_S)
            assert conn.recv_latest() is not None
    log = read_log(path)
    assert log["meta"]["complete"] and log["meta"]["records"] == 30
    assert log["meta"]["kind"] == "emulator" and log["meta"]["metadata"]["scene"] == "flat"
    np.testing.assert_allclose(log["sim_time"], 0.002 * np.arange(1, 31), atol=1e-9)
    np.testing.assert_array_equal(log["cmd_mode"], MODE_DAMPING)
    np.testing.assert_allclose(log["cmd_kd"], 0.75)
    assert (log["command_source"] == SOURCE_COMMAND).all()
    np.testing.assert_array_equal(log["state_tick"], 2 * np.arange(1, 31))
