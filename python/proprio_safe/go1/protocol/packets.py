"""Complete Go1 packets with every field: :class:`LowCmdPacket` and :class:`LowStatePacket`.

Field names are the SDK's in snake_case (``levelFlag`` -> ``level_flag``, ``tauEst`` ->
``tau_est``), values in SI units (rad, rad/s, N m, N m/rad, N m s/rad, m/s^2, degC, mV, mA).
Motor slots are in SDK order (FR, FL, RR, RL x hip, thigh, calf, then 8 unused slots). A
packet decodes whatever floats the bytes hold (NaN included); :meth:`LowStatePacket.low_state`
and :meth:`LowCmdPacket.motor_command` additionally require usable values.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ...lowlevel import MODE_SERVO, NUM_LEGS, NUM_MOTORS, LowState, MotorCommand
from .batch import LOW_CMD, LOW_STATE, PacketKind
from .values import (
    BytesLike,
    check_integers,
    low_state_from_arrays,
    mode_array,
    motor_array,
    motor_command_from_slots,
    state_array,
    to_fixed,
)
from .wire import (
    HEAD,
    LEVEL_LOWLEVEL,
    NUM_MOTOR_SLOTS,
    POS_STOP_F,
    VEL_STOP_F,
    WIRELESS_REMOTE_LENGTH,
    BadLengthError,
    BadValueError,
)

_BYTES_FIELDS = ("head", "wireless_remote")


def _slots(value: float = 0.0, dtype: type = np.float64) -> Callable[[], np.ndarray]:
    return lambda: np.full(NUM_MOTOR_SLOTS, value, dtype=dtype)


def _zeros(shape: int | tuple[int, ...], dtype: type) -> Callable[[], np.ndarray]:
    return lambda: np.zeros(shape, dtype=dtype)


@dataclass
class MotorCmds:
    """The 20 motor slots of a LowCmd (arrays of length 20; slots 0..11 are the legs).

    Defaults are the SDK's ``InitCmdData``: servo mode, q = PosStopF, dq = VelStopF, rest zero.

    Attributes:
        mode: mode byte (0x0A servo, 0x00 damping).
        q: target position, rad (float32 on the wire).
        dq: target velocity, rad/s (float32 on the wire).
        tau: feed-forward torque, N m (int16 in 1/256 N m).
        kp: position gain, N m/rad (int16 in 1/32).
        kd: velocity gain, N m s/rad (int16 in 1/16).
        reserve: 3 reserved uint32 per slot, shape (20, 3).
    """

    mode: np.ndarray = field(default_factory=_slots(MODE_SERVO, np.uint8))
    q: np.ndarray = field(default_factory=_slots(POS_STOP_F))
    dq: np.ndarray = field(default_factory=_slots(VEL_STOP_F))
    tau: np.ndarray = field(default_factory=_slots())
    kp: np.ndarray = field(default_factory=_slots())
    kd: np.ndarray = field(default_factory=_slots())
    reserve: np.ndarray = field(default_factory=_zeros((NUM_MOTOR_SLOTS, 3), np.uint32))


@dataclass
class BmsCmd:
    """Battery command: ``off`` = 0xA5 switches the battery off; 3 reserved bytes."""

    off: int = 0
    reserve: np.ndarray = field(default_factory=_zeros(3, np.uint8))


@dataclass
class MotorStates:
    """The 20 motor slots of a LowState (arrays of length 20; slots 0..11 are the legs).

    Attributes:
        mode: mode byte (0x0A servo, 0x00 damping, 0x08 overheat).
        q, dq: position rad, velocity rad/s (float32 on the wire).
        ddq: acceleration as the raw int16 the robot sends (the SDK converts it unscaled).
        tau_est: estimated torque, N m (int16 in 1/256 N m).
        q_raw, dq_raw: reserved float32.
        ddq_raw: reserved int16.
        temperature: motor temperature, degC (int8).
        reserve: 2 reserved uint32 per slot, shape (20, 2).
    """

    mode: np.ndarray = field(default_factory=_slots(0, np.uint8))
    q: np.ndarray = field(default_factory=_slots())
    dq: np.ndarray = field(default_factory=_slots())
    ddq: np.ndarray = field(default_factory=_slots())
    tau_est: np.ndarray = field(default_factory=_slots())
    q_raw: np.ndarray = field(default_factory=_slots())
    dq_raw: np.ndarray = field(default_factory=_slots())
    ddq_raw: np.ndarray = field(default_factory=_slots())
    temperature: np.ndarray = field(default_factory=_slots(0, np.int8))
    reserve: np.ndarray = field(default_factory=_zeros((NUM_MOTOR_SLOTS, 2), np.uint32))


@dataclass
class Imu:
    """IMU block of a LowState (body frame).

    Attributes:
        quaternion: orientation (w, x, y, z).
        gyroscope: angular velocity, rad/s.
        accelerometer: specific force, m/s^2.
        rpy: roll, pitch, yaw, rad.
        temperature: IMU temperature, degC (int8).
    """

    quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    gyroscope: np.ndarray = field(default_factory=_zeros(3, np.float64))
    accelerometer: np.ndarray = field(default_factory=_zeros(3, np.float64))
    rpy: np.ndarray = field(default_factory=_zeros(3, np.float64))
    temperature: int = 0


@dataclass
class BmsState:
    """Battery state of a LowState.

    Attributes:
        version_h, version_l: BMS firmware version bytes.
        bms_status: 0 wakeup, 1 discharge, 2 charge, 3 charger, 4 precharge, 5 charge_err,
            6 waterfall_light, 7 self_discharge, 8 junk.
        soc: state of charge, %.
        current: battery current, mA (int32).
        cycle: charge cycles.
        bq_ntc, mcu_ntc: temperatures, degC (2 x int8 each).
        cell_vol: 10 cell voltages, mV (uint8 in steps of 32 mV on the wire).
    """

    version_h: int = 0
    version_l: int = 0
    bms_status: int = 0
    soc: int = 0
    current: int = 0
    cycle: int = 0
    bq_ntc: np.ndarray = field(default_factory=_zeros(2, np.int8))
    mcu_ntc: np.ndarray = field(default_factory=_zeros(2, np.int8))
    cell_vol: np.ndarray = field(default_factory=_zeros(10, np.float64))


_P = typing.TypeVar("_P", bound="_Packet")


@dataclass
class _Packet:
    """The header both packets start with, and the conversion between a packet dataclass and
    its value record.

    Attributes:
        head: 2 bytes, FE EF. level_flag: 0xFF (low level). frame_reserve: reserved byte.
        sn, version: 2 uint32 each. band_width: uint16.
    """

    _kind: typing.ClassVar[PacketKind]

    head: bytes = HEAD
    level_flag: int = LEVEL_LOWLEVEL
    frame_reserve: int = 0
    sn: np.ndarray = field(default_factory=_zeros(2, np.uint32))
    version: np.ndarray = field(default_factory=_zeros(2, np.uint32))
    band_width: int = 0

    def to_values(self) -> np.ndarray:
        """This packet as a 0-D value record of ``kind.values_dtype``."""
        values = np.zeros((), self._kind.values_dtype)
        _fill(values, self, type(self).__name__)
        return values

    @classmethod
    def from_values(cls: type[_P], values: np.ndarray) -> _P:
        """Packet from one value record (as returned by ``decode_batch``)."""
        return _extract(np.asarray(values), cls)

    def encode(self) -> bytes:
        """The wire bytes; the CRC is computed (``self.crc`` is ignored)."""
        return self._kind.encode_batch(self.to_values()).tobytes()

    @classmethod
    def decode(cls: type[_P], data: BytesLike, *, verify: bool = True) -> _P:
        """Packet from wire bytes. Raises BadLengthError, and with ``verify`` BadHeadError or
        CrcError; any bytes of the right length decode without ``verify``."""
        _check_length(cls._kind, data)
        return cls.from_values(cls._kind.decode_batch(data, verify=verify)[0])


@dataclass
class LowCmdPacket(_Packet):
    """A complete LowCmd. The default is what ``InitCmdData`` leaves in a zeroed LowCmd.

    Attributes:
        head, level_flag, frame_reserve, sn, version, band_width: the header (:class:`_Packet`).
        motor_cmd: the 20 motor slots. bms: battery command.
        wireless_remote: 40 bytes. reserve: uint32. crc: as received (ignored when encoding).
    """

    _kind: typing.ClassVar[PacketKind] = LOW_CMD

    motor_cmd: MotorCmds = field(default_factory=MotorCmds)
    bms: BmsCmd = field(default_factory=BmsCmd)
    wireless_remote: bytes = bytes(WIRELESS_REMOTE_LENGTH)
    reserve: int = 0
    crc: int = 0

    def motor_command(self) -> MotorCommand:
        """Slots 0..11 as a :class:`MotorCommand`. Raises BadValueError for non-finite values
        or negative gains."""
        m = self.motor_cmd
        s = slice(0, NUM_MOTORS)
        return motor_command_from_slots(m.q[s], m.dq[s], m.tau[s], m.kp[s], m.kd[s], m.mode[s])

    @classmethod
    def from_motor_command(
        cls, cmd: MotorCommand, base: LowCmdPacket | None = None
    ) -> LowCmdPacket:
        """``base`` (default :class:`LowCmdPacket`) with slots 0..11 taken from ``cmd``."""
        packet = _extract(base.to_values() if base else LOW_CMD.zeros(1)[0], cls)
        for name, attr in (("q", "q"), ("dq", "dq"), ("tau", "tau"), ("kp", "kp"), ("kd", "kd")):
            getattr(packet.motor_cmd, attr)[:NUM_MOTORS] = motor_array(cmd, name)
        packet.motor_cmd.mode[:NUM_MOTORS] = mode_array(cmd.mode, "MotorCommand.mode")
        return packet


@dataclass
class LowStatePacket(_Packet):
    """A complete LowState.

    Attributes:
        head, level_flag, frame_reserve, sn, version, band_width: the header (:class:`_Packet`).
        imu: the IMU block. motor_state: the 20 motor slots. bms: battery state.
        foot_force: 4 int16 foot sensor readings (FR, FL, RR, RL). foot_force_est: 4 int16
        (reserved, usually 0). tick: robot time, ms (uint32). wireless_remote: 40 bytes
        (:mod:`proprio_safe.go1.protocol.remote`). reserve: uint32. crc: as received.
    """

    _kind: typing.ClassVar[PacketKind] = LOW_STATE

    imu: Imu = field(default_factory=Imu)
    motor_state: MotorStates = field(default_factory=MotorStates)
    bms: BmsState = field(default_factory=BmsState)
    foot_force: np.ndarray = field(default_factory=_zeros(NUM_LEGS, np.int16))
    foot_force_est: np.ndarray = field(default_factory=_zeros(NUM_LEGS, np.int16))
    tick: int = 0
    wireless_remote: bytes = bytes(WIRELESS_REMOTE_LENGTH)
    reserve: int = 0
    crc: int = 0

    def low_state(self) -> LowState:
        """The controller-side :class:`LowState` (slots 0..11). Raises BadValueError for
        non-finite values or a quaternion whose norm is not close to 1."""
        m, s = self.motor_state, slice(0, NUM_MOTORS)
        return low_state_from_arrays(
            self.imu.quaternion,
            self.imu.gyroscope,
            self.imu.accelerometer,
            m.q[s],
            m.dq[s],
            m.tau_est[s],
            self.foot_force,
            self.tick,
            self.wireless_remote,
        )

    @classmethod
    def from_low_state(cls, state: LowState, base: LowStatePacket | None = None) -> LowStatePacket:
        """``base`` (default :class:`LowStatePacket`) with the fields a LowState carries."""
        packet = _extract(base.to_values() if base else LOW_STATE.zeros(1)[0], cls)
        packet.imu.quaternion = state_array(state, "quaternion", 4).copy()
        packet.imu.gyroscope = state_array(state, "gyroscope", 3).copy()
        packet.imu.accelerometer = state_array(state, "accelerometer", 3).copy()
        for name in ("q", "dq", "tau_est"):
            getattr(packet.motor_state, name)[:NUM_MOTORS] = state_array(state, name, NUM_MOTORS)
        packet.foot_force = to_fixed(
            state_array(state, "foot_force", NUM_LEGS),
            1.0,
            np.dtype("<i2"),
            lambda i: f"LowState.foot_force[{i[0]}]",
        )
        packet.tick = state.tick
        packet.wireless_remote = bytes(state.wireless_remote)
        return packet


_NESTED: dict[type, dict[str, type]] = {}


def nested_packet_types(cls: type) -> dict[str, type]:
    """Field name -> dataclass type for the nested-dataclass fields of ``cls``."""
    if cls not in _NESTED:
        hints = typing.get_type_hints(cls)
        _NESTED[cls] = {
            f.name: hints[f.name]
            for f in dataclasses.fields(cls)
            if dataclasses.is_dataclass(hints[f.name])
        }
    return _NESTED[cls]


def _fill(record: np.ndarray, obj: typing.Any, where: str) -> None:
    """Writes a packet dataclass into a value record, checking shapes and integer ranges."""
    nested = nested_packet_types(type(obj))
    for f in dataclasses.fields(obj):
        name, value = f.name, getattr(obj, f.name)
        label = f"{where}.{name}"
        if name in nested:
            _fill(record[name], value, label)
            continue
        target = record[name]
        if name in _BYTES_FIELDS:
            raw = bytes(value)
            if len(raw) != target.size:
                raise BadValueError(f"{label}: got {len(raw)} bytes, expected {target.size}")
            record[name] = np.frombuffer(raw, np.uint8)
            continue
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise BadValueError(f"{label}: {value!r} is not numeric ({exc})") from None
        if arr.shape != target.shape:
            raise BadValueError(f"{label}: got shape {arr.shape}, expected {target.shape}")
        if target.dtype.kind in "iu":
            check_integers(arr, target.dtype, label)
        elif arr.dtype.kind not in "biuf":
            raise BadValueError(f"{label}: dtype {arr.dtype} is not numeric")
        record[name] = arr


def _extract(record: np.ndarray, cls: type) -> typing.Any:
    nested = nested_packet_types(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        value = record[f.name]
        if f.name in nested:
            kwargs[f.name] = _extract(value, nested[f.name])
        elif f.name in _BYTES_FIELDS:
            kwargs[f.name] = np.asarray(value).tobytes()
        elif np.ndim(value) == 0:
            kwargs[f.name] = float(value) if np.asarray(value).dtype.kind == "f" else int(value)
        else:
            kwargs[f.name] = np.array(value)
    return cls(**kwargs)


def _check_length(kind: PacketKind, data: BytesLike) -> None:
    if len(data) != kind.length:
        raise BadLengthError(f"{kind.name}: got {len(data)} bytes, expected {kind.length}")
