"""The Go1 log file: fixed-size binary records behind a JSON header, written off the loop thread.

Layout (all integers little-endian; described in docs/go1_logs.md)::

    offset 0      8 bytes   magic b"PSGO1LOG"
    offset 8      uint32    format version (LOG_FORMAT_VERSION)
    offset 12     uint32    header length H
    offset 16     H bytes   header, UTF-8 JSON: {"format", "version", "kind", "fields",
                            "record_size", "metadata"}
    offset 16+H   n records of "record_size" bytes each: a packed numpy structured dtype whose
                  fields are listed in the header as [name, typestr, shape]
    then, if the file was closed cleanly, a trailer:
                  F bytes JSON footer, uint32 F, 8 bytes magic b"PSLOGEND"

A file without the trailer (the writer was killed) is still readable: :func:`read_log` takes
every whole record and reports ``complete = False``.

:class:`LogWriter` fills records in place in a preallocated chunk; a full chunk goes to a
background thread that writes it, and the loop continues in the next free chunk. If the writer
falls more than ``max_pending_chunks`` behind, records are dropped and counted rather than
blocking the loop.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import struct
import threading
from typing import Any, Mapping

import numpy as np

from ...errors import ProprioSafeError
from ...jsonio import dumps
from ..protocol.wire import subfield

MAGIC = b"PSGO1LOG"
TRAILER_MAGIC = b"PSLOGEND"
LOG_FORMAT_VERSION = 2
#: Versions :func:`read_log` reads. Version 2 added the runner's sensor-fault columns
#: (:data:`~proprio_safe.go1.logs.records.RUNNER_FIELDS_SINCE_V2`); a version-1 runner log gets
#: them filled (zero counters, NaN offsets and gains) so that readers see one layout.
READABLE_VERSIONS = (1, 2)
FORMAT_NAME = "proprio_safe.go1.log"

_PREFIX = struct.Struct("<8sII")
_TRAILER = struct.Struct("<I8s")
_log = logging.getLogger(__name__)


class LogFormatError(ProprioSafeError, ValueError):
    """A file is not a Go1 log or its header is malformed; the message says where."""


def dtype_fields(dtype: np.dtype) -> list[list[Any]]:
    """The header's ``fields``: [name, typestr, shape] per field of a packed structured dtype."""
    out = []
    for name in dtype.names or ():
        sub, _ = subfield(dtype, name)
        base = sub.base if sub.shape else sub
        out.append([name, base.str, list(sub.shape)])
    return out


def dtype_from_fields(fields: Any, where: str) -> np.dtype:
    """Rebuilds the record dtype from a header's ``fields``; LogFormatError if malformed."""
    try:
        return np.dtype([(str(n), str(t), tuple(int(s) for s in shape)) for n, t, shape in fields])
    except (TypeError, ValueError) as exc:
        raise LogFormatError(
            f"{where}: header.fields is not a list of [name, type, shape] ({exc})"
        ) from None


class LogWriter:
    """Writes records of one structured dtype to a log file.

    Args:
        path: output file (created or truncated; parent directories are created).
        dtype: the record type, a packed numpy structured dtype with explicit byte order.
        kind: what the records are (``"runner"``, ``"emulator"``, ...), stored in the header.
        metadata: JSON-serialisable dict stored in the header (configuration, robot address,
            software version, ...).
        chunk_records: records per preallocated chunk (one chunk is written at a time).
        max_pending_chunks: full chunks allowed to wait for the writer thread before records
            are dropped.

    Attributes:
        records: records committed so far (written, waiting or dropped).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        dtype: np.dtype,
        *,
        kind: str,
        metadata: Mapping[str, Any] | None = None,
        chunk_records: int = 500,
        max_pending_chunks: int = 64,
    ) -> None:
        dtype = np.dtype(dtype)
        if dtype.names is None or dtype.isalignedstruct:
            raise ValueError(f"LogWriter.dtype: {dtype} (expected a packed structured dtype)")
        if chunk_records < 1 or max_pending_chunks < 1:
            raise ValueError(
                f"chunk_records {chunk_records}, max_pending_chunks {max_pending_chunks} "
                "(expected both >= 1)"
            )
        self.path = os.fspath(path)
        self.dtype = dtype
        header = {
            "format": FORMAT_NAME,
            "version": LOG_FORMAT_VERSION,
            "kind": str(kind),
            "fields": dtype_fields(dtype),
            "record_size": dtype.itemsize,
            "metadata": dict(metadata or {}),
        }
        blob = dumps(header, indent=None).encode()  # strict: the configuration is finite
        parent = os.path.dirname(self.path)
        if parent:
            os.makedirs(parent, exist_ok=True)
        self._file = open(self.path, "wb")
        self._file.write(_PREFIX.pack(MAGIC, LOG_FORMAT_VERSION, len(blob)))
        self._file.write(blob)
        self._chunk_records = int(chunk_records)
        self._max_pending = int(max_pending_chunks)
        self._free: list[np.ndarray] = [np.zeros(chunk_records, dtype) for _ in range(2)]
        self._chunk = self._free.pop()
        self._chunk_bytes = self._chunk.view(np.uint8).data
        self._n = 0
        self.records = 0
        self._dropped_loop = 0
        self._dropped_writer = 0
        self._error: BaseException | None = None
        self._queue: queue.Queue[tuple[np.ndarray, int] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._closed = False
        self._thread = threading.Thread(target=self._write_loop, name="go1-log-writer", daemon=True)
        self._thread.start()

    @property
    def dropped(self) -> int:
        """Records dropped because the writer thread fell behind or a write failed."""
        return self._dropped_loop + self._dropped_writer

    def next_record(self) -> np.void:
        """The record to fill for this tick (a zeroed view into the chunk); call
        :meth:`commit` when it is filled."""
        return self._chunk[self._n]

    def commit(self) -> None:
        """Keeps the record returned by :meth:`next_record`; hands a full chunk to the writer."""
        self._n += 1
        self.records += 1
        if self._n == self._chunk_records:
            self._hand_off()

    def append(self, record: bytes | bytearray | memoryview) -> None:
        """Copies one whole record (``dtype.itemsize`` bytes of this writer's dtype) into the
        chunk and commits it: one copy, for a caller that builds its record in a buffer of its
        own (:class:`~proprio_safe.go1.logs.runner_row.RunnerRow`)."""
        size = self.dtype.itemsize
        at = self._n * size
        self._chunk_bytes[at : at + size] = record
        self.commit()

    def _hand_off(self) -> None:
        chunk, n = self._chunk, self._n
        self._n = 0
        if self._error is not None or self._queue.qsize() >= self._max_pending:
            self._dropped_loop += n  # the chunk is reused: its records are lost
            chunk.view(np.uint8).fill(0)
            return
        self._queue.put((chunk, n))
        with self._lock:
            free = self._free.pop() if self._free else None
        self._chunk = free if free is not None else np.zeros(self._chunk_records, self.dtype)
        self._chunk_bytes = self._chunk.view(np.uint8).data

    def _write_loop(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            chunk, n = item
            try:
                if self._error is None:
                    self._file.write(chunk[:n].tobytes())
            except OSError as exc:  # disk full, ...: keep the loop running, report on close
                self._error = exc
                _log.error("log %s: write failed (%s); further records are dropped", self.path, exc)
            if self._error is not None:
                self._dropped_writer += n
            chunk.view(np.uint8).fill(0)  # reused chunks start zeroed, off the loop thread
            with self._lock:
                self._free.append(chunk)

    def close(self, footer: Mapping[str, Any] | None = None) -> None:
        """Writes the partial chunk and the trailer (``footer``: JSON-serialisable summary),
        waits for the writer thread and closes the file. Idempotent. Raises OSError if a write
        failed (after closing the file)."""
        if self._closed:
            return
        self._closed = True
        if self._n:
            self._hand_off()
        self._queue.put(None)
        self._thread.join()
        try:
            if self._error is None:
                # the timing of a loop that never ticked is null
                blob = dumps(
                    {"records": self.records - self.dropped, "dropped": self.dropped,
                     **dict(footer or {})},
                    non_finite="null", indent=None,
                ).encode()
                self._file.write(blob)
                self._file.write(_TRAILER.pack(len(blob), TRAILER_MAGIC))
        finally:
            self._file.close()
        if self._error is not None:
            raise OSError(f"log {self.path}: {self._error}") from self._error

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _fill_missing_runner_fields(out: dict[str, Any], n: int) -> None:
    """Adds the columns an older runner log lacks (records.RUNNER_FIELDS_SINCE_V2): zero
    counters, NaN floats."""
    from .records import RUNNER_FIELDS_SINCE_V2, RUNNER_RECORD

    for name in RUNNER_FIELDS_SINCE_V2:
        if name in out:
            continue
        sub, _ = subfield(RUNNER_RECORD, name)
        base = sub.base if sub.shape else sub
        fill = np.nan if base.kind == "f" else 0
        out[name] = np.full((n, *sub.shape), fill, dtype=base)


def read_log(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads a log file.

    Returns:
        A dict with one numpy array per record field (leading dimension: the record count, in
        the order written) and ``"meta"``: a dict with ``format_version``, ``kind``,
        ``metadata`` (the writer's header metadata), ``footer`` (the trailer dict, or None if
        the file was not closed cleanly), ``complete`` (trailer present), ``records`` and
        ``trailing_bytes`` (bytes of a cut-off last record, ignored).

    Raises:
        LogFormatError: not a log file, unknown version or a malformed header.

    A runner log of an older format version gets the columns added since (zero counters, NaN
    floats; :data:`READABLE_VERSIONS`).
    """
    where = os.fspath(path)
    with open(where, "rb") as f:
        data = f.read()
    if len(data) < _PREFIX.size:
        raise LogFormatError(f"{where}: {len(data)} bytes, too short for a log header")
    magic, version, header_len = _PREFIX.unpack_from(data, 0)
    if magic != MAGIC:
        raise LogFormatError(f"{where}: magic {magic!r}, expected {MAGIC!r}")
    if version not in READABLE_VERSIONS:
        raise LogFormatError(f"{where}: format version {version}, expected one of "
                             f"{', '.join(map(str, READABLE_VERSIONS))}")
    start = _PREFIX.size + header_len
    if start > len(data):
        raise LogFormatError(f"{where}: header of {header_len} bytes runs past the end of the file")
    try:
        header = json.loads(data[_PREFIX.size : start].decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LogFormatError(f"{where}: header is not UTF-8 JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise LogFormatError(f"{where}: header.format is not {FORMAT_NAME!r}")
    dtype = dtype_from_fields(header.get("fields"), where)
    if dtype.itemsize != header.get("record_size"):
        raise LogFormatError(
            f"{where}: header.record_size {header.get('record_size')!r} does not match the "
            f"fields ({dtype.itemsize} bytes)"
        )
    end, footer = len(data), None
    if end - start >= _TRAILER.size:
        footer_len, tail = _TRAILER.unpack_from(data, end - _TRAILER.size)
        footer_at = end - _TRAILER.size - footer_len
        if tail == TRAILER_MAGIC and footer_at >= start:
            try:
                footer = json.loads(data[footer_at : end - _TRAILER.size].decode())
                end = footer_at
            except (UnicodeDecodeError, json.JSONDecodeError):
                footer = None  # record bytes that happened to end like a trailer
    n = (end - start) // dtype.itemsize
    records = np.frombuffer(data, dtype, count=n, offset=start)
    out: dict[str, Any] = {name: np.array(records[name]) for name in dtype.names or ()}
    if header.get("kind") == "runner":
        _fill_missing_runner_fields(out, int(n))
    out["meta"] = {
        "format_version": version,
        "kind": header.get("kind"),
        "metadata": header.get("metadata", {}),
        "footer": footer,
        "complete": footer is not None,
        "records": int(n),
        "trailing_bytes": int(end - start - n * dtype.itemsize),
    }
    return out
