"""Per-tick Go1 codec, byte-identical to unitree_legged_sdk 3.8 (Go1), with one preallocated
buffer per direction.

Client side: :class:`LowCmdEncoder` (:class:`~proprio_safe.lowlevel.MotorCommand` -> 614 bytes)
and :class:`LowStateDecoder` (807 bytes -> :class:`~proprio_safe.lowlevel.LowState`). Robot side
(emulator): :class:`LowCmdDecoder` and :class:`LowStateEncoder`. Motor slots 12..19 and every
field the controller currency does not carry come from a base packet (default: ``InitCmdData``
for commands): a complete packet (:mod:`.packets`, itself a batch of one (:mod:`.batch`)).

Encoding raises :class:`~proprio_safe.go1.BadValueError` naming the field, motor, value and
allowed range for values the wire cannot hold (non-finite, beyond float32, fixed point beyond
int16); nothing wraps. Decoding raises only :class:`~proprio_safe.go1.protocol.wire.ProtocolError`
subclasses: BadLengthError, BadHeadError (head or level flag), CrcError, BadValueError
(non-finite values, negative gains, a quaternion whose norm is not close to 1).
"""

from __future__ import annotations

import math
import struct
from typing import Callable

import numpy as np

from ...lowlevel import NUM_LEGS, NUM_MOTORS, LowState, MotorCommand
from .batch import LOW_CMD, LOW_STATE, PacketKind
from .crc import crc32
from .layout import (
    LOW_CMD_ORDER,
    LOW_CMD_STRUCT,
    LOW_STATE_NUMERIC,
    LOW_STATE_ORDER,
    LOW_STATE_STRUCT,
)
from .packets import LowCmdPacket, LowStatePacket
from .values import (
    COMMAND_MODES,
    F32_MAX,
    BytesLike,
    check_unit_norm,
    first_nonfinite,
    mode_array,
    motor_array,
    motor_command_from_slots,
    state_array,
    to_fixed,
    to_float32,
)
from .wire import (
    HEAD,
    LEVEL_LOWLEVEL,
    LOW_CMD_DTYPE,
    LOW_STATE_DTYPE,
    MOTOR_CMD_DTYPE,
    MOTOR_STATE_DTYPE,
    WIRELESS_REMOTE_LENGTH,
    BadHeadError,
    BadLengthError,
    BadValueError,
    CrcError,
    field_offset,
)

__all__ = ["LowCmdDecoder", "LowCmdEncoder", "LowStateDecoder", "LowStateEncoder"]


def _slot_view(buf: bytearray, dtype: np.dtype, base: int, stride: int, shape: tuple) -> np.ndarray:
    """Strided view of motor slots 0..11 inside a packet buffer (no copy)."""
    inner = (dtype.itemsize,) if len(shape) == 2 else ()
    return np.ndarray(shape, dtype, buffer=buf, offset=base, strides=(stride, *inner))


class _Buffer:
    """One packet-sized preallocated buffer with a CRC check/fill."""

    def __init__(self, kind: PacketKind) -> None:
        self._kind = kind
        self.buffer = bytearray(kind.length)
        self._crc_at = kind.length - 4

    def load(self, data: BytesLike) -> None:
        """Copies ``data`` in and checks length, head, level flag and CRC (ProtocolError)."""
        kind, buf = self._kind, self.buffer
        if len(data) != kind.length:
            raise BadLengthError(f"{kind.name}: got {len(data)} bytes, expected {kind.length}")
        buf[:] = data
        if buf[0] != HEAD[0] or buf[1] != HEAD[1]:
            raise BadHeadError(f"{kind.name}: head {bytes(buf[:2]).hex(' ')}, expected fe ef")
        if buf[2] != LEVEL_LOWLEVEL:
            raise BadHeadError(f"{kind.name}: level flag 0x{buf[2]:02x}, expected 0xff")
        stored = struct.unpack_from("<I", buf, self._crc_at)[0]
        computed = crc32(buf)
        if stored != computed:
            raise CrcError(
                f"{kind.name}: CRC 0x{stored:08x} in the packet, 0x{computed:08x} computed"
            )

    def seal(self) -> memoryview:
        """Writes the CRC and returns a view of the packet (valid until the next write)."""
        struct.pack_into("<I", self.buffer, self._crc_at, crc32(self.buffer))
        return memoryview(self.buffer)


_CMD_SLOT = field_offset(LOW_CMD_DTYPE, ("motorCmd",))
_STATE_SLOT = field_offset(LOW_STATE_DTYPE, ("motorState",))
_CMD_FIXED_SCALES = np.array([[256.0], [32.0], [16.0]])  # tau, Kp, Kd (wire order)
_CMD_INV_SCALES = np.repeat(1.0 / _CMD_FIXED_SCALES[:, 0], NUM_MOTORS)
# Inner bounds of the fast check (|q|, |dq| <= float32 max; |tau| < 127.99, |Kp| < 1023.9,
# |Kd| < 2047.9): inside them every value encodes; outside, the exact check decides.
_CMD_FAST_BOUNDS = np.array([[F32_MAX], [F32_MAX], [127.99], [1023.9], [2047.9]])
_ALL_INSIDE_CMD = b"\x01" * (5 * NUM_MOTORS)


class LowCmdEncoder:
    """MotorCommand -> 614-byte LowCmd, into one preallocated buffer (client hot path).

    Slots 0..11 get mode, q, dq, tau, Kp, Kd from the command; everything else comes from the
    base packet (default: ``InitCmdData``, so slots 12..19 are servo mode, PosStopF, VelStopF).
    """

    def __init__(self, base: LowCmdPacket | None = None) -> None:
        self._packet = _Buffer(LOW_CMD)
        buf, stride = self._packet.buffer, MOTOR_CMD_DTYPE.itemsize
        self._mode = _slot_view(buf, np.dtype(np.uint8), _CMD_SLOT, stride, (NUM_MOTORS,))
        self._q_dq = _slot_view(buf, np.dtype("<f4"), _CMD_SLOT + 1, stride, (NUM_MOTORS, 2))
        self._fixed = _slot_view(buf, np.dtype("<i2"), _CMD_SLOT + 9, stride, (NUM_MOTORS, 3))
        self._stage = np.empty((5, NUM_MOTORS))  # q, dq, tau, kp, kd
        self._check = np.empty((5, NUM_MOTORS))
        self._inside = np.empty((5, NUM_MOTORS), dtype=bool)
        self._stage32 = np.empty((5, NUM_MOTORS), dtype=np.float32)
        self._inv_bounds = np.repeat(1.0 / _CMD_FAST_BOUNDS, NUM_MOTORS, axis=1)
        self._scales32 = np.repeat(_CMD_FIXED_SCALES, NUM_MOTORS, axis=1).astype(np.float32)
        self.set_base(base if base is not None else LowCmdPacket())

    def set_base(self, packet: LowCmdPacket) -> None:
        """Sets every field from ``packet`` (header, SN, version, bandWidth, all slots, bms...)."""
        self._packet.buffer[:] = packet.encode()

    def encode(self, cmd: MotorCommand) -> memoryview:
        """The LowCmd bytes for ``cmd``; the view is valid until the next ``encode``.

        Raises BadValueError naming the field, motor, value and allowed range for non-finite
        values, values beyond float32, or fixed-point values beyond int16.
        """
        s = self._stage
        s[0] = motor_array(cmd, "q")
        s[1] = motor_array(cmd, "dq")
        s[2] = motor_array(cmd, "tau")
        s[3] = motor_array(cmd, "kp")
        s[4] = motor_array(cmd, "kd")
        mode = mode_array(cmd.mode, "MotorCommand.mode")
        check = np.abs(s, out=self._check)
        check *= self._inv_bounds
        # every value inside (False for NaN); a byte compare is cheaper than a .max() reduction
        if np.less_equal(check, 1.0, out=self._inside).tobytes() == _ALL_INSIDE_CMD:
            s32 = self._stage32
            np.copyto(s32, s, casting="same_kind")
            fixed = s32[2:]
            fixed *= self._scales32
            self._q_dq[...] = s32[:2].T
            self._fixed[...] = fixed.T  # float -> int16 truncates toward zero, as cvttss2si
        else:  # near or beyond a limit, or not finite: the exact per-field check decides
            self._encode_checked(s)
        self._mode[...] = mode
        return self._packet.seal()

    def encode_bytes(self, cmd: MotorCommand) -> bytes:
        """As :meth:`encode`, returning a bytes copy."""
        return bytes(self.encode(cmd))

    def _encode_checked(self, stage: np.ndarray) -> None:
        def describe(name: str) -> Callable[[tuple], str]:
            return lambda idx: f"MotorCommand.{name}[{idx[0]}] (LowCmd.motorCmd[{idx[0]}])"

        q = to_float32(stage[0], describe("q"))
        dq = to_float32(stage[1], describe("dq"))
        fixed = [
            to_fixed(stage[2 + row], float(scale), np.dtype("<i2"), describe(name))
            for row, (name, scale) in enumerate(zip(("tau", "kp", "kd"), _CMD_FIXED_SCALES[:, 0]))
        ]
        self._q_dq[:, 0], self._q_dq[:, 1] = q, dq
        self._fixed[...] = np.stack(fixed, axis=1)


class LowCmdDecoder:
    """614-byte LowCmd -> MotorCommand, through one preallocated buffer (robot side)."""

    def __init__(self) -> None:
        self._packet = _Buffer(LOW_CMD)
        buf, stride = self._packet.buffer, MOTOR_CMD_DTYPE.itemsize
        self._mode = _slot_view(buf, np.dtype(np.uint8), _CMD_SLOT, stride, (NUM_MOTORS,))
        self._q_dq = _slot_view(buf, np.dtype("<f4"), _CMD_SLOT + 1, stride, (NUM_MOTORS, 2))
        self._fixed = _slot_view(buf, np.dtype("<i2"), _CMD_SLOT + 9, stride, (NUM_MOTORS, 3))

    def load(self, data: BytesLike) -> None:
        """Copies a datagram in; BadLengthError, BadHeadError or CrcError if it is not a LowCmd."""
        self._packet.load(data)

    @property
    def buffer(self) -> bytes:
        """The last loaded packet's bytes."""
        return bytes(self._packet.buffer)

    def motor_command(self) -> MotorCommand:
        """Slots 0..11 of the loaded packet (new arrays, slices of one float64 array).
        BadValueError for non-finite values, negative gains or a mode other than servo or
        damping."""
        values = LOW_CMD_STRUCT.unpack_from(self._packet.buffer)
        arr = np.array(values)[LOW_CMD_ORDER]  # q, dq, tau, Kp, Kd
        arr[24:] *= _CMD_INV_SCALES  # exact: powers of two
        modes = values[0::6]
        if (
            not math.isfinite(sum(values))
            or min(values[4::6] + values[5::6]) < 0
            or not set(modes) <= COMMAND_MODES
        ):
            return motor_command_from_slots(
                arr[0:12], arr[12:24], arr[24:36], arr[36:48], arr[48:60], self._mode
            )  # raises BadValueError naming the field
        return MotorCommand(
            tau=arr[24:36], q=arr[0:12], dq=arr[12:24], kp=arr[36:48], kd=arr[48:60],
            mode=np.array(modes, dtype=np.uint8),
        )

    def packet(self) -> LowCmdPacket:
        """The loaded packet with every field."""
        return LowCmdPacket.decode(self._packet.buffer, verify=False)

    def decode(self, data: BytesLike) -> MotorCommand:
        """``load`` then ``motor_command``."""
        self.load(data)
        return self.motor_command()


_IMU_AT = field_offset(LOW_STATE_DTYPE, ("imu",))
_FOOT_FORCE_AT = field_offset(LOW_STATE_DTYPE, ("footForce",))
_TICK_AT = field_offset(LOW_STATE_DTYPE, ("tick",))
_REMOTE_AT = field_offset(LOW_STATE_DTYPE, ("wirelessRemote",))
_TAU_EST_AT = _STATE_SLOT + field_offset(MOTOR_STATE_DTYPE, ("tauEst",))
_IMU_FLOATS = 10  # quaternion, gyroscope, accelerometer (the LowState part of the IMU block)
#: LowState fields staged by the fast encoder: (name, start, size) in one float64 array.
_STATE_STAGE = (
    ("quaternion", 0, 4), ("gyroscope", 4, 3), ("accelerometer", 7, 3), ("q", 10, NUM_MOTORS),
    ("dq", 22, NUM_MOTORS), ("tau_est", 34, NUM_MOTORS), ("foot_force", 46, NUM_LEGS),
)
# Inner bounds of the fast check (float32 range; |tau_est| < 127.99 N m, |foot force| < 32767):
# inside them every value encodes; outside, the exact check decides.
_STATE_FAST_BOUNDS = np.concatenate(
    [np.full(34, F32_MAX), np.full(NUM_MOTORS, 127.99), np.full(NUM_LEGS, 32766.0)]
)


class _StateViews:
    """Views of the LowState fields a controller-side LowState carries, inside a buffer."""

    def __init__(self, buf: bytearray) -> None:
        stride = MOTOR_STATE_DTYPE.itemsize
        self.imu = np.ndarray((_IMU_FLOATS,), "<f4", buffer=buf, offset=_IMU_AT)
        self.q_dq = _slot_view(buf, np.dtype("<f4"), _STATE_SLOT + 1, stride, (NUM_MOTORS, 2))
        self.tau_est = _slot_view(buf, np.dtype("<i2"), _TAU_EST_AT, stride, (NUM_MOTORS,))
        self.foot_force = np.ndarray((NUM_LEGS,), "<i2", buffer=buf, offset=_FOOT_FORCE_AT)


class LowStateDecoder:
    """807-byte LowState -> LowState, through one preallocated buffer (client hot path)."""

    def __init__(self) -> None:
        self._packet = _Buffer(LOW_STATE)
        self._views = _StateViews(self._packet.buffer)

    def load(self, data: BytesLike) -> None:
        """Copies a datagram in; BadLengthError, BadHeadError or CrcError if it is not a
        LowState."""
        self._packet.load(data)

    @property
    def tick(self) -> int:
        """Tick (ms) of the loaded packet."""
        return struct.unpack_from("<I", self._packet.buffer, _TICK_AT)[0]

    def low_state(self) -> LowState:
        """The loaded packet as a LowState (new arrays, all slices of one float64 array).
        BadValueError for non-finite values or a quaternion whose norm is not close to 1.

        One precompiled struct read (:data:`.layout.LOW_STATE_STRUCT`) takes
        every field; float32 NaN bit patterns (signalling ones too) convert without a warning.
        """
        values = LOW_STATE_STRUCT.unpack_from(self._packet.buffer)
        numeric = values[:LOW_STATE_NUMERIC]
        if not math.isfinite(sum(numeric)):  # float32 values cannot overflow
            floats = np.array(numeric)[LOW_STATE_ORDER]
            raise BadValueError(
                first_nonfinite(
                    "LowState",
                    ("quaternion", "gyroscope", "accelerometer", "q", "dq"),
                    (floats[0:4], floats[4:7], floats[7:10], floats[10:22], floats[22:34]),
                )
            )
        check_unit_norm(values[0:4])
        arr = np.array(numeric)[LOW_STATE_ORDER]
        tau_est = arr[34:46]
        tau_est *= 1.0 / 256.0  # exact: a power of two
        return LowState(
            quaternion=arr[0:4],
            gyroscope=arr[4:7],
            accelerometer=arr[7:10],
            q=arr[10:22],
            dq=arr[22:34],
            tau_est=tau_est,
            foot_force=arr[46:50],
            tick=values[LOW_STATE_NUMERIC],
            wireless_remote=values[LOW_STATE_NUMERIC + 1],
        )

    def packet(self) -> LowStatePacket:
        """The loaded packet with every field."""
        return LowStatePacket.decode(self._packet.buffer, verify=False)

    def decode(self, data: BytesLike) -> LowState:
        """``load`` then ``low_state``."""
        self.load(data)
        return self.low_state()


class LowStateEncoder:
    """LowState -> 807-byte LowState packet, into one preallocated buffer (robot side).

    quaternion, gyroscope, accelerometer, q, dq, tauEst (slots 0..11), footForce, tick and
    wirelessRemote come from the LowState; everything else (rpy, temperatures, ddq, bms, SN, ...)
    from the base packet, which :meth:`set_base` replaces.
    """

    def __init__(self, base: LowStatePacket | None = None) -> None:
        self._packet = _Buffer(LOW_STATE)
        self._views = _StateViews(self._packet.buffer)
        n = _STATE_STAGE[-1][1] + _STATE_STAGE[-1][2]
        self._stage = np.empty(n)  # quaternion, gyroscope, accelerometer, q, dq, tau_est, ff
        self._check = np.empty(n)
        self._inside = np.empty(n, dtype=bool)
        self._all_inside = b"\x01" * n
        self._fixed32 = np.empty(n - _IMU_FLOATS - 2 * NUM_MOTORS, dtype=np.float32)
        self._inv_bounds = 1.0 / _STATE_FAST_BOUNDS
        self.set_base(base if base is not None else LowStatePacket())

    def set_base(self, packet: LowStatePacket) -> None:
        """Sets every field from ``packet``."""
        self._packet.buffer[:] = packet.encode()

    def encode(self, state: LowState) -> memoryview:
        """The packet bytes for ``state``; the view is valid until the next ``encode``.
        Raises BadValueError naming the field for values the wire cannot hold."""
        stage = self._stage
        try:
            for name, at, size in _STATE_STAGE:
                stage[at : at + size] = getattr(state, name)
        except (ValueError, TypeError):  # a wrong shape or type: the exact path names it
            return self._encode_checked(state)
        check = np.abs(stage, out=self._check)
        check *= self._inv_bounds
        tick = state.tick
        inside = np.less_equal(check, 1.0, out=self._inside).tobytes() == self._all_inside
        if not (inside and type(tick) is int and 0 <= tick < 2**32):  # NaN: not inside
            return self._encode_checked(state)
        v, buf = self._views, self._packet.buffer
        v.imu[...] = stage[:_IMU_FLOATS]
        v.q_dq[...] = stage[_IMU_FLOATS : _IMU_FLOATS + 2 * NUM_MOTORS].reshape(2, NUM_MOTORS).T
        fixed = self._fixed32
        np.copyto(fixed, stage[_IMU_FLOATS + 2 * NUM_MOTORS :], casting="same_kind")
        fixed[:NUM_MOTORS] *= 256.0  # the float32 value times the scale, as the SDK
        v.tau_est[...] = fixed[:NUM_MOTORS]  # float -> int16 truncates toward zero
        v.foot_force[...] = fixed[NUM_MOTORS:]
        struct.pack_into("<I", buf, _TICK_AT, tick)
        remote = state.wireless_remote
        if len(remote) != WIRELESS_REMOTE_LENGTH:
            raise BadValueError(f"LowState.wireless_remote: got {len(remote)} bytes, expected 40")
        buf[_REMOTE_AT : _REMOTE_AT + WIRELESS_REMOTE_LENGTH] = remote
        return self._packet.seal()

    def _encode_checked(self, state: LowState) -> memoryview:
        """The exact per-field path: BadValueError names the field, motor, value and range."""
        v, buf = self._views, self._packet.buffer

        def named(name: str) -> Callable[[tuple], str]:
            return lambda idx: f"LowState.{name}[{idx[0]}]"

        for name, at in (("quaternion", 0), ("gyroscope", 4), ("accelerometer", 7)):
            value = np.asarray(getattr(state, name), dtype=np.float64)
            size = 4 if name == "quaternion" else 3
            if value.shape != (size,):
                raise BadValueError(f"LowState.{name}: got shape {value.shape}, expected ({size},)")
            v.imu[at : at + size] = to_float32(value, named(name))
        for col, name in enumerate(("q", "dq")):
            v.q_dq[:, col] = to_float32(state_array(state, name, NUM_MOTORS), named(name))
        v.tau_est[...] = to_fixed(
            state_array(state, "tau_est", NUM_MOTORS), 256.0, np.dtype("<i2"), named("tau_est")
        )
        v.foot_force[...] = to_fixed(
            state_array(state, "foot_force", NUM_LEGS), 1.0, np.dtype("<i2"), named("foot_force")
        )
        tick = state.tick
        if not isinstance(tick, (int, np.integer)) or not 0 <= int(tick) < 2**32:
            raise BadValueError(f"LowState.tick: {tick!r} is not a uint32 millisecond count")
        struct.pack_into("<I", buf, _TICK_AT, int(tick))
        remote = bytes(state.wireless_remote)
        if len(remote) != WIRELESS_REMOTE_LENGTH:
            raise BadValueError(f"LowState.wireless_remote: got {len(remote)} bytes, expected 40")
        buf[_REMOTE_AT : _REMOTE_AT + WIRELESS_REMOTE_LENGTH] = remote
        return self._packet.seal()
