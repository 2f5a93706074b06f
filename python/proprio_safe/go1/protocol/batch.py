"""Many Go1 packets at once as numpy structured arrays.

:data:`LOW_CMD` and :data:`LOW_STATE` encode and decode batches between wire bytes and "values"
records: the wire layout with snake_case names in which the fixed-point and float32 fields are
float64 physical values (``motor_cmd.tau`` N m, ``motor_state.tau_est`` N m, ``bms.cell_vol``
mV, ...). Integer fields keep their wire types.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...lowlevel import MODE_SERVO
from .crc import crc32_batch
from .values import BytesLike, describe_field, snake_case_name, to_fixed, to_float32
from .wire import (
    HEAD,
    LEVEL_LOWLEVEL,
    LOW_CMD_DTYPE,
    LOW_CMD_FIXED_POINT,
    LOW_STATE_DTYPE,
    LOW_STATE_FIXED_POINT,
    POS_STOP_F,
    VEL_STOP_F,
    BadHeadError,
    BadLengthError,
    BadValueError,
    CrcError,
    subfield,
)


@dataclass(frozen=True)
class FieldSpec:
    """One leaf field: its path in the wire and values dtypes and how it converts."""

    wire_path: tuple[str, ...]
    value_path: tuple[str, ...]
    scale: float | None  # fixed-point scale, None if not fixed point
    is_float: bool  # float32 on the wire


def _walk(dtype: np.dtype, fixed: dict, prefix: tuple[str, ...] = ()) -> tuple[np.dtype, list]:
    """Values dtype (snake_case names, float64 for float/fixed-point leaves) and its leaves."""
    fields, leaves = [], []
    for name in dtype.names or ():
        sub = subfield(dtype, name)[0]
        path = (*prefix, name)
        if sub.base.names:
            value_type, sub_leaves = _walk(sub.base, fixed, path)
            leaves += sub_leaves
        else:
            is_fixed, is_float = path in fixed, sub.base.kind == "f"
            physical = is_fixed or is_float
            value_type = np.dtype(np.float64) if physical else sub.base.newbyteorder("=")
            value_path = tuple(snake_case_name(p) for p in path)
            leaves.append(FieldSpec(path, value_path, fixed.get(path), is_float and not is_fixed))
        fields.append((snake_case_name(name), value_type, sub.shape))
    return np.dtype(fields), leaves


def get_field(array: np.ndarray, path: tuple[str, ...]) -> np.ndarray:
    """The (nested) field ``path`` of a structured array, as a view."""
    for name in path:
        array = array[name]
    return array


class PacketKind:
    """Batch codec for one packet type (:data:`LOW_CMD` or :data:`LOW_STATE`).

    Attributes:
        name: ``"LowCmd"`` or ``"LowState"``.
        wire_dtype: the packed wire layout (:mod:`proprio_safe.go1.protocol.wire`).
        values_dtype: the same layout in snake_case names with fixed-point and float32 leaves
            as float64 physical values (e.g. ``motor_cmd.tau`` in N m, ``bms.cell_vol`` in mV).
        length: wire length in bytes.
    """

    def __init__(self, name: str, wire_dtype: np.dtype, fixed: dict, defaults: Callable) -> None:
        self.name = name
        self.wire_dtype = wire_dtype
        self.values_dtype, self.fields = _walk(wire_dtype, fixed)
        self.length = wire_dtype.itemsize
        self._defaults = defaults

    def zeros(self, n: int) -> np.ndarray:
        """``n`` value records holding the default packet (head, level flag; InitCmdData)."""
        values = np.zeros(n, self.values_dtype)
        self._defaults(values)
        return values

    def records(self, data: BytesLike | np.ndarray) -> np.ndarray:
        """Wire records viewing ``data``: concatenated packets, an (N, length) uint8 array, or
        already a wire-dtype array. Raises BadLengthError if the length is not a multiple."""
        if isinstance(data, np.ndarray):
            if data.dtype == self.wire_dtype:
                return data.reshape(-1)
            if data.dtype != np.uint8:
                raise BadValueError(
                    f"{self.name}: packets must be bytes, uint8 or wire records, got {data.dtype}"
                )
            raw = data.reshape(-1)
        else:
            raw = np.frombuffer(data, dtype=np.uint8)
        if raw.size % self.length:
            raise BadLengthError(
                f"{self.name}: {raw.size} bytes is not a whole number of {self.length}-byte packets"
            )
        return np.ascontiguousarray(raw).view(self.wire_dtype)

    def valid(self, data: BytesLike | np.ndarray) -> np.ndarray:
        """Boolean mask, True where a packet has head FE EF, level flag 0xFF and a correct CRC."""
        records = self.records(data)
        return self._head_ok(records) & self._crc_ok(records)

    def _head_ok(self, records: np.ndarray) -> np.ndarray:
        head = records["head"]
        return (
            (head[:, 0] == HEAD[0])
            & (head[:, 1] == HEAD[1])
            & (records["levelFlag"] == LEVEL_LOWLEVEL)
        )

    def _crc_ok(self, records: np.ndarray) -> np.ndarray:
        rows = records.view(np.uint8).reshape(len(records), self.length)
        return crc32_batch(rows) == records["crc"]

    def encode_batch(self, values: np.ndarray) -> np.ndarray:
        """Value records (shape () or (N,)) -> wire records of the same shape, CRC filled in.

        ``result.tobytes()`` is the concatenated packets. Raises BadValueError naming the packet,
        field and motor of the first value that cannot be encoded.
        """
        values = np.asarray(values)
        if values.dtype != self.values_dtype or values.ndim > 1:
            raise BadValueError(
                f"{self.name}.encode_batch: expected a 0-D or 1-D array of the values dtype, "
                f"got {values.dtype} with shape {values.shape}"
            )
        flat = values.reshape(-1)
        out = np.zeros(flat.shape, self.wire_dtype)
        for leaf in self.fields:
            src, dst = get_field(flat, leaf.value_path), get_field(out, leaf.wire_path)

            def describe(idx: tuple, leaf: FieldSpec = leaf) -> str:
                where = describe_field(self.name, self.wire_dtype, leaf.wire_path, idx[1:])
                return where if values.ndim == 0 else f"packet {idx[0]}: {where}"

            if leaf.scale is not None:
                dst[...] = to_fixed(src, leaf.scale, dst.dtype, describe)
            elif leaf.is_float:
                dst[...] = to_float32(src, describe)
            else:
                dst[...] = src
        out["crc"] = crc32_batch(out.view(np.uint8).reshape(len(out), self.length))
        return out.reshape(values.shape)

    def decode_batch(self, data: BytesLike | np.ndarray, *, verify: bool = True) -> np.ndarray:
        """Packets -> value records of shape (N,).

        With ``verify`` (default) raises BadHeadError or CrcError naming the first bad packet;
        without, decodes every packet as it is (use :meth:`valid` to filter).
        """
        records = self.records(data)
        if verify:
            for check, error, what in (
                (self._head_ok, BadHeadError, "head/level flag is not FE EF FF"),
                (self._crc_ok, CrcError, "CRC does not match"),
            ):
                ok = check(records)
                if not ok.all():
                    i = int(np.argmin(ok))
                    raise error(f"{self.name} packet {i}: {what}")
        values = np.zeros(records.shape, self.values_dtype)
        with np.errstate(invalid="ignore"):  # signalling-NaN bit patterns convert silently
            for leaf in self.fields:
                src, dst = get_field(records, leaf.wire_path), get_field(values, leaf.value_path)
                dst[...] = src / leaf.scale if leaf.scale is not None else src
        return values


def _low_cmd_defaults(values: np.ndarray) -> None:
    """InitCmdData: head, level flag, every slot in servo mode with no position/velocity target."""
    values["head"] = np.frombuffer(HEAD, np.uint8)
    values["level_flag"] = LEVEL_LOWLEVEL
    values["motor_cmd"]["mode"] = MODE_SERVO
    values["motor_cmd"]["q"] = POS_STOP_F
    values["motor_cmd"]["dq"] = VEL_STOP_F


def _low_state_defaults(values: np.ndarray) -> None:
    values["head"] = np.frombuffer(HEAD, np.uint8)
    values["level_flag"] = LEVEL_LOWLEVEL
    values["imu"]["quaternion"] = (1.0, 0.0, 0.0, 0.0)


#: Batch codec of the 614-byte LowCmd.
LOW_CMD = PacketKind("LowCmd", LOW_CMD_DTYPE, LOW_CMD_FIXED_POINT, _low_cmd_defaults)
#: Batch codec of the 807-byte LowState.
LOW_STATE = PacketKind("LowState", LOW_STATE_DTYPE, LOW_STATE_FIXED_POINT, _low_state_defaults)
