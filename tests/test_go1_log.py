"""The Go1 log file format: records across chunks read back in order with header metadata and
trailer, a file cut off mid-record (writer killed) still reads, and non-logs are rejected."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from proprio_safe.go1.logs.log import MAGIC, LogFormatError, LogWriter, read_log
from proprio_safe.go1.logs.records import RUNNER_RECORD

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
    path.write_bytes(MAGIC + struct.pack("<II", 2, 0))
    with pytest.raises(LogFormatError, match="version 2"):
        read_log(path)


def test_the_runner_record_is_packed_little_endian():
    assert not RUNNER_RECORD.isalignedstruct
    for name in RUNNER_RECORD.names:
        typestr = RUNNER_RECORD.fields[name][0].base.str  # what the header stores
        assert typestr[0] in "<|", name
