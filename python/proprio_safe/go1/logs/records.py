"""Record layouts of the Go1 logs (:mod:`proprio_safe.go1.logs.log`): one record per loop tick.

:data:`RUNNER_RECORD` is what :class:`~proprio_safe.go1.OnboardRunner` writes and
:data:`EMULATOR_RECORD` what :class:`~proprio_safe.go1.Go1Emulator` writes. Every field
is documented in docs/go1_logs.md. Units are SI; arrays are in motor order (FR, FL, RR, RL x
hip, thigh, calf) or leg order; "no value" is NaN for floats.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any, Mapping, Tuple

import numpy as np

from ...lowlevel import NUM_LEGS, NUM_MOTORS, LowState, MotorCommand
from ..link.connection import LinkCounters
from ..protocol.wire import subfield

M, L = NUM_MOTORS, NUM_LEGS


class RunnerState(IntEnum):
    """The onboard runner's state: the ``runner_state`` field of :data:`RUNNER_RECORD`.

    Defined with the record (and re-exported by :mod:`proprio_safe.go1.runner.onboard`), so
    that reading a log needs nothing from the runner."""

    WAIT_STATE = 0
    STAND_UP = 1
    WALK = 2
    DAMPING = 3

_STATE_FIELDS = [
    ("state_tick", "<u4", ()),
    ("quaternion", "<f4", (4,)),
    ("gyroscope", "<f4", (3,)),
    ("accelerometer", "<f4", (3,)),
    ("q", "<f4", (M,)),
    ("dq", "<f4", (M,)),
    ("tau_est", "<f4", (M,)),
    ("foot_force", "<f4", (L,)),
    ("wireless_remote", "u1", (40,)),
]

_MOTOR_FIELDS = [
    ("cmd_mode", "u1", (M,)),
    ("cmd_tau", "<f4", (M,)),
    ("cmd_q", "<f4", (M,)),
    ("cmd_dq", "<f4", (M,)),
    ("cmd_kp", "<f4", (M,)),
    ("cmd_kd", "<f4", (M,)),
]

#: One OnboardRunner tick.
RUNNER_RECORD = np.dtype(
    [
        ("t", "<f8", ()),
        ("t_scheduled", "<f8", ()),
        ("work_s", "<f4", ()),
        ("loop_tick", "<u8", ()),
        ("runner_state", "u1", ()),
        ("sent", "u1", ()),
        ("safety", "<u2", ()),
        ("state_fresh", "u1", ()),
        ("state_age_s", "<f4", ()),
        *_STATE_FIELDS,
        ("user_vx", "<f4", ()),
        ("user_vy", "<f4", ()),
        ("user_yaw_rate", "<f4", ()),
        ("user_gait", "u1", ()),
        *_MOTOR_FIELDS,
        ("est_position", "<f4", (3,)),
        ("est_velocity", "<f4", (3,)),
        ("est_rpy", "<f4", (3,)),
        ("plane_normal", "<f4", (3,)),
        ("plane_d", "<f4", ()),
        ("contacts", "u1", (L,)),
        ("scheduled_swing", "u1", (L,)),
        ("contact_prob", "<f4", (L,)),
        ("forces", "<f4", (L, 3)),
        ("mpc_solves", "<u4", ()),
        ("last_solve_time_s", "<f4", ()),
        ("mpc_solution_age_s", "<f4", ()),
        ("link_received", "<u4", ()),
        ("link_accepted", "<u4", ()),
        ("link_rejected", "<u4", ()),
        ("link_stale", "<u4", ()),
        ("link_duplicated", "<u4", ()),
        ("link_lost", "<u4", ()),
        # Sensor-fault counters of the controller (since its reset) and the foot-force model
        # (format version 2; absent from version-1 logs).
        ("stale_imu_samples", "<u4", ()),
        ("repeated_states", "<u4", ()),
        ("force_calibrations", "<u4", ()),
        ("force_offsets", "<f4", (L,)),
        ("force_gains", "<f4", (L,)),
    ]
)

#: RUNNER_RECORD fields added by log format version 2 (a version-1 runner log has all the
#: others): :func:`~proprio_safe.go1.logs.log.read_log` fills them for an old log.
RUNNER_FIELDS_SINCE_V2 = ("stale_imu_samples", "repeated_states", "force_calibrations",
                          "force_offsets", "force_gains")

#: One Go1Emulator tick (includes ground truth: the emulator log is for scoring only).
EMULATOR_RECORD = np.dtype(
    [
        ("t", "<f8", ()),
        ("sim_time", "<f8", ()),
        ("command_source", "u1", ()),
        ("commands_received", "<u4", ()),
        *_MOTOR_FIELDS,
        *_STATE_FIELDS,
        ("true_base_pos", "<f8", (3,)),
        ("true_base_quat", "<f4", (4,)),
        ("true_base_lin_vel_world", "<f4", (3,)),
        ("fell", "u1", ()),
    ]
)

#: Controller.status() key -> the RUNNER_RECORD field it is logged in.
STATUS_FIELDS: Mapping[str, str] = {
    "base_position": "est_position",
    "base_velocity": "est_velocity",
    "rpy": "est_rpy",
    "plane_normal": "plane_normal",
    "plane_d": "plane_d",
    "contacts": "contacts",
    "scheduled_swing": "scheduled_swing",
    "contact_prob": "contact_prob",
    "forces": "forces",
    "mpc_solves": "mpc_solves",
    "last_solve_time_s": "last_solve_time_s",
}
#: Logged when the controller reports them (an async MPC does), NaN otherwise; never counted
#: as missing.
OPTIONAL_STATUS_FIELDS: Mapping[str, str] = {
    "mpc_solution_age_s": "mpc_solution_age_s",
}
#: The sensor-fault counters and the foot-force model: logged when the controller reports them
#: (zero counters, NaN offsets and gains otherwise); never counted as missing.
FAULT_STATUS_FIELDS: Tuple[str, ...] = RUNNER_FIELDS_SINCE_V2
_FAULT_COUNTERS = ("stale_imu_samples", "repeated_states", "force_calibrations")
_FLOAT_STATUS = tuple(
    log
    for log in (*STATUS_FIELDS.values(), *OPTIONAL_STATUS_FIELDS.values())
    if subfield(RUNNER_RECORD, log)[0].base.kind == "f"
)


def fill_state(row: np.void, state: LowState | None) -> None:
    """Writes a LowState's fields into ``row`` (NaN floats and zero tick when ``state`` is
    None)."""
    if state is None:
        for name, typ, _ in _STATE_FIELDS:
            if typ == "<f4":
                row[name] = np.nan
        return
    row["state_tick"] = state.tick
    row["quaternion"] = state.quaternion
    row["gyroscope"] = state.gyroscope
    row["accelerometer"] = state.accelerometer
    row["q"] = state.q
    row["dq"] = state.dq
    row["tau_est"] = state.tau_est
    row["foot_force"] = state.foot_force
    row["wireless_remote"] = np.frombuffer(state.wireless_remote, np.uint8)


def fill_motor_command(row: np.void, cmd: MotorCommand | None) -> None:
    """Writes a MotorCommand's fields (NaN floats, mode 0xFF when ``cmd`` is None)."""
    if cmd is None:
        row["cmd_mode"] = 0xFF
        for name in ("cmd_tau", "cmd_q", "cmd_dq", "cmd_kp", "cmd_kd"):
            row[name] = np.nan
        return
    row["cmd_mode"] = cmd.mode
    row["cmd_tau"] = cmd.tau
    row["cmd_q"] = cmd.q
    row["cmd_dq"] = cmd.dq
    row["cmd_kp"] = cmd.kp
    row["cmd_kd"] = cmd.kd


def fill_status(row: np.void, status: Mapping[str, Any] | None, missing: set[str]) -> None:
    """Writes the logged Controller.status() entries (NaN when ``status`` is None); adds the
    names of logged keys absent from ``status`` to ``missing``."""
    if status is None:
        for name in _FLOAT_STATUS:
            row[name] = np.nan
        fill_fault_status(row, None)
        return
    for key, name in STATUS_FIELDS.items():
        value = status.get(key)
        if value is None:
            missing.add(key)
            if name in _FLOAT_STATUS:
                row[name] = np.nan
            continue
        row[name] = value
    for key, name in OPTIONAL_STATUS_FIELDS.items():
        value = status.get(key)
        row[name] = np.nan if value is None else value
    fill_fault_status(row, status)


def fill_fault_status(row: np.void, status: Mapping[str, Any] | None) -> None:
    """Writes the fault counters (saturating at 2**32 - 1; 0 when not reported) and the
    foot-force offsets and gains (NaN when not reported)."""
    for name in FAULT_STATUS_FIELDS:
        value = None if status is None else status.get(name)
        if name in _FAULT_COUNTERS:
            row[name] = 0 if value is None else min(int(value), 2**32 - 1)
        else:
            row[name] = np.nan if value is None else value


def fill_link(row: np.void, c: LinkCounters) -> None:
    """Writes the link counters (cumulative, saturating at 2**32 - 1)."""
    cap = 2**32 - 1
    row["link_received"] = min(c.received, cap)
    row["link_accepted"] = min(c.accepted, cap)
    row["link_rejected"] = min(c.bad_length + c.bad_head + c.crc_errors + c.bad_value, cap)
    row["link_stale"] = min(c.stale, cap)
    row["link_duplicated"] = min(c.duplicated, cap)
    row["link_lost"] = min(c.lost, cap)
