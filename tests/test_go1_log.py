"""The Go1 log file format: records across chunks read back in order with header metadata and
trailer, a file cut off mid-record (writer killed) still reads, and non-logs are rejected; the
runner's record built in place is the one the per-field fillers write."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from proprio_safe.go1.link.connection import LinkCounters
from proprio_safe.go1.logs.log import MAGIC, LogFormatError, LogWriter, read_log
from proprio_safe.go1.logs.records import (
    RUNNER_RECORD,
    fill_link,
    fill_motor_command,
    fill_state,
    fill_status,
)
from proprio_safe.go1.logs.runner_row import RunnerRow
from proprio_safe.lowlevel import LowState, MotorCommand

DTYPE = np.dtype([("t", "<f8"), ("q", "<f4", (12,)), ("mode", "u1", (12,)), ("n", "<u4")])


def write(path, n: int, chunk: int = 7) -> None:
    with LogWriter(path, DTYPE, kind="test", metadata={"robot": ["1.2.3.4", 8007]},
                   chunk_records=chunk) as log:
        for i in range(n):
            row = log.next_record()
            row["t"] = 0.002 * i
            row["q"] = np.arange(12) + i
            row["mode"] = i % 256
            row["n"] = i
            log.commit()


def test_records_written_across_chunks_read_back_in_order_with_metadata(tmp_path):
    path = tmp_path / "a.log"
    write(path, 53)
    log = read_log(path)
    meta = log["meta"]
    assert meta["complete"] and meta["records"] == 53 and meta["trailing_bytes"] == 0
    assert meta["kind"] == "test" and meta["metadata"] == {"robot": ["1.2.3.4", 8007]}
    assert meta["footer"]["records"] == 53 and meta["footer"]["dropped"] == 0
    np.testing.assert_array_equal(log["n"], np.arange(53))
    np.testing.assert_allclose(log["t"], 0.002 * np.arange(53))
    np.testing.assert_array_equal(log["q"][10], np.arange(12) + 10)
    assert log["q"].shape == (53, 12) and log["q"].dtype == np.float32


def test_reused_chunks_start_zeroed(tmp_path):
    path = tmp_path / "z.log"
    with LogWriter(path, DTYPE, kind="test", chunk_records=4) as log:
        for i in range(12):
            row = log.next_record()
            if i < 4:
                row["n"] = 99  # later records leave n unset: they must read 0, not 99
            log.commit()
    np.testing.assert_array_equal(read_log(path)["n"], [99] * 4 + [0] * 8)


def test_a_log_cut_off_mid_record_reads_its_whole_records(tmp_path):
    path = tmp_path / "b.log"
    write(path, 20)
    data = path.read_bytes()
    footer_len = struct.unpack_from("<I", data, len(data) - 12)[0]
    records_end = len(data) - 12 - footer_len
    path.write_bytes(data[: records_end - 5])  # killed while writing record 20
    log = read_log(path)
    assert not log["meta"]["complete"] and log["meta"]["footer"] is None
    assert log["meta"]["records"] == 19 and log["meta"]["trailing_bytes"] == DTYPE.itemsize - 5
    np.testing.assert_array_equal(log["n"], np.arange(19))


def test_files_that_are_not_logs_are_rejected(tmp_path):
    path = tmp_path / "c.log"
    path.write_bytes(b"not a log at all")
    with pytest.raises(LogFormatError, match="magic"):
        read_log(path)
    header = json.dumps({"format": "other"}).encode()
    path.write_bytes(MAGIC + struct.pack("<II", 1, len(header)) + header)
    with pytest.raises(LogFormatError, match="format"):
        read_log(path)
    path.write_bytes(MAGIC + struct.pack("<II", 99, 0))
    with pytest.raises(LogFormatError, match="version 99"):
        read_log(path)


def test_the_runner_record_is_packed_little_endian():
    assert not RUNNER_RECORD.isalignedstruct
    for name in RUNNER_RECORD.names:
        typestr = RUNNER_RECORD.fields[name][0].base.str  # what the header stores
        assert typestr[0] in "<|", name


def _status(rng: np.random.Generator, *, with_age: bool = True) -> dict:
    status = {
        "base_position": rng.normal(size=3).tolist(), "base_velocity": rng.normal(size=3).tolist(),
        "rpy": rng.normal(size=3).tolist(), "plane_normal": [0.0, 0.1, 0.99],
        "plane_d": 0.01, "contacts": [True, False, True, False],
        "scheduled_swing": [False, True, False, True],
        "contact_prob": rng.uniform(size=4).tolist(), "forces": rng.normal(size=(4, 3)).tolist(),
        "mpc_solves": 17, "last_solve_time_s": 0.004, "mpc_execution": "async",
    }
    if with_age:
        status["mpc_solution_age_s"] = 0.006
    return status


class _Source:
    def __init__(self, status: dict) -> None:
        self._status = status

    def status(self) -> dict:
        return self._status


def _field_by_field(state, cmd, status, missing) -> np.ndarray:
    """The record as the per-field fillers of records.py write it into a zeroed row."""
    rec = np.zeros(1, RUNNER_RECORD)
    row = rec[0]
    row["t"], row["t_scheduled"], row["work_s"], row["loop_tick"] = 1.5, 1.498, 3e-4, 750
    row["runner_state"], row["sent"], row["safety"], row["state_fresh"] = 2, 1, 4, 1
    row["state_age_s"] = 0.002
    fill_state(row, state)
    if state is None:
        row["user_vx"] = row["user_vy"] = row["user_yaw_rate"] = np.nan
        row["user_gait"] = 255
    else:
        row["user_vx"], row["user_vy"], row["user_yaw_rate"], row["user_gait"] = 0.3, 0, 0.1, 1
    fill_motor_command(row, cmd)
    fill_status(row, status, missing)
    counters = LinkCounters(received=9, accepted=7, crc_errors=1, bad_head=1, lost=2 ** 33)
    fill_link(row, counters)
    return rec


@pytest.mark.parametrize("case", ["walk", "no_age", "missing_key", "nothing"])
def test_the_runner_row_built_in_place_equals_the_field_by_field_record(case):
    rng = np.random.default_rng(3)
    state = LowState(
        quaternion=np.array([0.99, 0.0, 0.1, 0.0]), gyroscope=rng.normal(size=3),
        accelerometer=rng.normal(size=3), q=rng.normal(size=12), dq=rng.normal(size=12),
        tau_est=rng.normal(size=12), foot_force=rng.uniform(0, 200, 4), tick=1234,
        wireless_remote=bytes(range(40)),
    )
    cmd = MotorCommand(tau=rng.normal(size=12), q=rng.normal(size=12), dq=rng.normal(size=12),
                       kp=np.full(12, 20.0), kd=np.full(12, 0.5))
    status = None if case == "nothing" else _status(rng, with_age=case != "no_age")
    if case == "missing_key":
        del status["rpy"]
    if case == "nothing":
        state = cmd = None
    expected = _field_by_field(state, cmd, status, missing_old := set())
    row = RunnerRow()
    row.buffer[:] = bytes(range(256)) * (len(row.buffer) // 256) + bytes(len(row.buffer) % 256)
    row.head(1.5, 1.498, 3e-4, 750, 2, 1, 4, True, 0.002, 0 if state is None else state.tick)
    row.state(state)
    if state is None:
        row.no_user()
    else:
        row.user(0.3, 0.0, 0.1, 1)
    row.command(cmd)
    if status is None:
        row.status.clear()
    else:
        row.status.read(_Source(status))
    row.link(LinkCounters(received=9, accepted=7, crc_errors=1, bad_head=1, lost=2 ** 33))
    got = np.frombuffer(row.buffer, RUNNER_RECORD)
    for name in RUNNER_RECORD.names:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)
    assert row.status.missing == missing_old == ({"rpy"} if case == "missing_key" else set())


def test_appended_records_read_back_as_written(tmp_path):
    path = tmp_path / "r.log"
    row = RunnerRow()
    with LogWriter(path, RUNNER_RECORD, kind="runner", chunk_records=3) as log:
        for i in range(8):
            row.head(0.002 * i, 0.002 * i, 1e-4, i, 2, 1, 0, True, 0.0, 2 * i)
            log.append(row.buffer)
    run = read_log(path)
    np.testing.assert_array_equal(run["loop_tick"], np.arange(8))
    np.testing.assert_array_equal(run["state_tick"], 2 * np.arange(8))
