"""Go1 wire codec: layouts, CRC, fixed point, round trips, fuzzing, and byte equality with the
unitree_legged_sdk 3.8 Python binding (the real peer) on loopback."""

from __future__ import annotations

import dataclasses
import socket
import struct
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from proprio_safe.go1.protocol import wire
from proprio_safe.go1.protocol.batch import LOW_CMD, LOW_STATE, get_field
from proprio_safe.go1.protocol.codec import (
    LowCmdDecoder,
    LowCmdEncoder,
    LowStateDecoder,
    LowStateEncoder,
)
from proprio_safe.go1.protocol.crc import crc32, crc32_batch, crc32_bitwise
from proprio_safe.go1.protocol.packets import (
    BmsCmd,
    Imu,
    LowCmdPacket,
    LowStatePacket,
    nested_packet_types,
)
from proprio_safe.go1.protocol.remote import WirelessRemote, decode_wireless_remote
from proprio_safe.go1.protocol.wire import BadValueError, CrcError, ProtocolError
from proprio_safe.lowlevel import NUM_MOTORS, LowState, MotorCommand

# ---------------------------------------------------------------- layout and CRC


def test_wire_offsets_match_the_fact_sheet_tables():
    cmd = {
        "motorCmd": 22,
        "bms": 562,
        "wirelessRemote": 566,
        "reserve": 606,
        "crc": 610,
    }
    state = {
        "imu": 22,
        "motorState": 75,
        "bms": 715,
        "footForce": 739,
        "footForceEst": 747,
        "tick": 755,
        "wirelessRemote": 759,
        "reserve": 799,
        "crc": 803,
    }
    for name, off in cmd.items():
        assert wire.field_offset(wire.LOW_CMD_DTYPE, (name,)) == off, name
    for name, off in state.items():
        assert wire.field_offset(wire.LOW_STATE_DTYPE, (name,)) == off, name
    assert wire.LOW_CMD_DTYPE.itemsize == 614 and wire.LOW_STATE_DTYPE.itemsize == 807
    motor_state = {"ddq": 9, "tauEst": 11, "q_raw": 13, "ddq_raw": 21, "temperature": 23}
    for name, off in motor_state.items():
        assert wire.field_offset(wire.MOTOR_STATE_DTYPE, (name,)) == off, name


def test_crc_of_init_cmd_data_packet_is_the_test_vector():
    data = LowCmdPacket().encode()
    assert data[610:614] == bytes.fromhex("e2f07f34")
    assert crc32(data) == crc32_bitwise(data, 152) == 0x347FF0E2


@pytest.mark.parametrize("length", [614, 807, 129])
def test_fast_and_batch_crc_equal_the_bitwise_reference_on_random_packets(length):
    rng = np.random.default_rng(length)
    packets = rng.integers(0, 256, (20, length), dtype=np.uint8)
    reference = [crc32_bitwise(row.tobytes(), (length >> 2) - 1) for row in packets]
    assert [crc32(row.tobytes()) for row in packets] == reference
    assert crc32_batch(packets).tolist() == reference


# ---------------------------------------------------------------- fixed point


@pytest.mark.parametrize(
    ("field", "value", "wire_value"),
    [
        ("tau", -0.65, -166),
        ("tau", -3.999, -1023),
        ("kp", 20.0, 640),
        ("kp", 5.3, 169),
        ("kd", 0.5, 8),
        ("kd", 1.07, 17),
    ],
)
def test_fixed_point_truncates_toward_zero_like_the_sdk_examples(field, value, wire_value):
    cmd = MotorCommand.zeros()
    getattr(cmd, field)[4] = value
    rec = np.frombuffer(LowCmdEncoder().encode_bytes(cmd), wire.LOW_CMD_DTYPE)[0]
    wire_name = {"tau": "tau", "kp": "Kp", "kd": "Kd"}[field]
    assert rec["motorCmd"][wire_name][4] == wire_value


@pytest.mark.parametrize(
    ("field", "value"),
    [("tau", 128.0), ("tau", -128.004), ("kp", 1024.0), ("kd", 2048.0), ("kd", -2048.1)],
)
def test_fixed_point_overflow_raises_naming_field_motor_value_and_range(field, value):
    cmd = MotorCommand.zeros()
    getattr(cmd, field)[7] = value
    with pytest.raises(BadValueError) as info:
        LowCmdEncoder().encode(cmd)
    text = str(info.value)
    assert f"{field}[7]" in text and repr(value) in text and "< value <" in text
    packet = LowCmdPacket.from_motor_command(cmd)
    with pytest.raises(BadValueError, match=r"motorCmd\[7\]"):
        packet.encode()


def test_fixed_point_extremes_encode_without_wrapping():
    cmd = MotorCommand.zeros()
    cmd.tau[:3] = (127.999, -128.0038, -128.0)
    cmd.kp[0], cmd.kd[0] = 1023.99, 2047.99
    rec = np.frombuffer(LowCmdEncoder().encode_bytes(cmd), wire.LOW_CMD_DTYPE)[0]
    assert rec["motorCmd"]["tau"][:3].tolist() == [32767, -32768, -32768]
    assert rec["motorCmd"]["Kp"][0] == 32767 and rec["motorCmd"]["Kd"][0] == 32767


@pytest.mark.parametrize("field", ["q", "dq", "tau", "kp", "kd"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e39])
def test_non_finite_or_beyond_float32_command_values_are_rejected(field, bad):
    cmd = MotorCommand.zeros()
    getattr(cmd, field)[2] = bad
    with pytest.raises(BadValueError, match=rf"{field}\[2\]"):
        LowCmdEncoder().encode(cmd)


def test_command_with_wrong_shape_is_rejected_not_broadcast():
    cmd = MotorCommand.zeros()
    cmd.q = np.zeros(11)
    with pytest.raises(BadValueError, match=r"MotorCommand.q: got shape \(11,\)"):
        LowCmdEncoder().encode(cmd)
    cmd = MotorCommand.zeros()
    cmd.mode = np.full(12, 300)
    with pytest.raises(BadValueError, match="mode"):
        LowCmdEncoder().encode(cmd)


def test_modes_other_than_servo_and_damping_are_rejected_both_ways():
    cmd = MotorCommand.zeros()
    cmd.mode[4] = 0x08
    with pytest.raises(BadValueError, match=r"mode\[4\]: mode 0x08"):
        LowCmdEncoder().encode(cmd)
    packet = LowCmdPacket()
    packet.motor_cmd.mode[4] = 0x08
    with pytest.raises(BadValueError, match=r"mode\[4\]: mode 0x08"):
        LowCmdDecoder().decode(packet.encode())


# ---------------------------------------------------------------- round trips and paths agree


def random_command(rng: np.random.Generator) -> MotorCommand:
    cmd = MotorCommand(
        tau=rng.uniform(-127.9, 127.9, NUM_MOTORS),
        q=rng.normal(0.0, 2.0, NUM_MOTORS),
        dq=rng.normal(0.0, 20.0, NUM_MOTORS),
        kp=rng.uniform(0.0, 1023.9, NUM_MOTORS),
        kd=rng.uniform(0.0, 2047.9, NUM_MOTORS),
        mode=rng.choice(np.array([0x0A, 0x00], dtype=np.uint8), NUM_MOTORS),
    )
    stop = rng.random(NUM_MOTORS) < 0.2
    cmd.q[stop], cmd.dq[stop] = wire.POS_STOP_F, wire.VEL_STOP_F
    # Exact multiples of the resolution, and values a hair below/above them.
    grid = rng.random(NUM_MOTORS) < 0.3
    cmd.tau[grid] = np.round(cmd.tau[grid] * 256) / 256 + rng.choice([-1e-9, 0.0, 1e-9])
    return cmd


def random_state_packet(rng: np.random.Generator) -> LowStatePacket:
    """A LowStatePacket with random values in every field, all on the wire grid."""
    values = LOW_STATE.zeros(1)
    raw = rng.integers(0, 256, LOW_STATE.values_dtype.itemsize, dtype=np.uint8)
    ints = np.frombuffer(raw.tobytes(), LOW_STATE.values_dtype).copy()
    for leaf in LOW_STATE.fields:
        src, dst = get_field(ints, leaf.value_path), get_field(values, leaf.value_path)
        if leaf.scale is not None:
            info = np.iinfo(get_field(np.zeros(1, wire.LOW_STATE_DTYPE), leaf.wire_path).dtype)
            counts = rng.integers(info.min, info.max, size=src.shape, endpoint=True)
            dst[...] = counts / leaf.scale
        elif leaf.is_float:
            dst[...] = rng.normal(0.0, 10.0, src.shape).astype(np.float32)
        else:
            dst[...] = src
    packet = LowStatePacket.from_values(values[0])
    packet.head, packet.level_flag = wire.HEAD, wire.LEVEL_LOWLEVEL
    q = rng.normal(size=4)
    packet.imu.quaternion = (q / np.linalg.norm(q)).astype(np.float32).astype(np.float64)
    return packet


def test_fast_encoder_equals_full_packet_encoding_on_random_commands():
    rng = np.random.default_rng(1)
    base = LowCmdPacket(sn=np.array([3, 4], np.uint32), band_width=0x3AC0, reserve=77)
    encoder = LowCmdEncoder(base)
    for _ in range(200):
        cmd = random_command(rng)
        assert encoder.encode_bytes(cmd) == LowCmdPacket.from_motor_command(cmd, base).encode()


def test_command_round_trips_within_wire_resolution():
    rng = np.random.default_rng(2)
    encoder, decoder = LowCmdEncoder(), LowCmdDecoder()
    for _ in range(100):
        cmd = random_command(rng)
        back = decoder.decode(encoder.encode(cmd))
        np.testing.assert_array_equal(back.q, cmd.q.astype(np.float32))
        np.testing.assert_array_equal(back.dq, cmd.dq.astype(np.float32))
        for name, scale in (("tau", 256), ("kp", 32), ("kd", 16)):
            want = np.trunc(getattr(cmd, name).astype(np.float32) * scale) / scale
            np.testing.assert_array_equal(getattr(back, name), want)
        np.testing.assert_array_equal(back.mode, cmd.mode)


def test_command_slots_12_to_19_keep_init_cmd_data():
    rec = np.frombuffer(LowCmdEncoder().encode_bytes(MotorCommand.damping()), wire.LOW_CMD_DTYPE)[0]
    slots = rec["motorCmd"][12:]
    assert (slots["mode"] == 0x0A).all()
    assert (slots["q"] == np.float32(wire.POS_STOP_F)).all()
    assert (slots["dq"] == np.float32(wire.VEL_STOP_F)).all()
    assert (slots["tau"] == 0).all() and (slots["Kp"] == 0).all() and (slots["Kd"] == 0).all()
    assert bytes(rec["head"]) == b"\xfe\xef" and rec["levelFlag"] == 0xFF


def test_state_packet_round_trips_every_field_exactly():
    rng = np.random.default_rng(3)
    for _ in range(30):
        packet = random_state_packet(rng)
        data = packet.encode()
        back = LowStatePacket.decode(data)
        assert back.encode() == data
        np.testing.assert_array_equal(back.motor_state.tau_est, packet.motor_state.tau_est)
        np.testing.assert_array_equal(back.bms.cell_vol, packet.bms.cell_vol)
        np.testing.assert_array_equal(back.motor_state.temperature, packet.motor_state.temperature)
        np.testing.assert_array_equal(back.foot_force_est, packet.foot_force_est)
        assert (back.sn.tolist(), back.tick, back.reserve) == (
            packet.sn.tolist(),
            packet.tick,
            packet.reserve,
        )


def test_fast_state_decoder_equals_full_packet_low_state():
    rng = np.random.default_rng(4)
    decoder = LowStateDecoder()
    for _ in range(30):
        data = random_state_packet(rng).encode()
        fast, full = decoder.decode(data), LowStatePacket.decode(data).low_state()
        for name in ("quaternion", "gyroscope", "accelerometer", "q", "dq", "tau_est"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(full, name))
        np.testing.assert_array_equal(fast.foot_force, full.foot_force)
        assert (fast.tick, fast.wireless_remote) == (full.tick, full.wireless_remote)
        fast.validate()


def test_state_encoder_keeps_base_fields_and_round_trips_low_state():
    rng = np.random.default_rng(5)
    base = random_state_packet(rng)
    encoder, decoder = LowStateEncoder(base), LowStateDecoder()
    state = random_state_packet(rng).low_state()
    data = bytes(encoder.encode(state))
    back = decoder.decode(data)
    for name in ("quaternion", "gyroscope", "accelerometer", "q", "dq", "tau_est", "foot_force"):
        np.testing.assert_array_equal(getattr(back, name), getattr(state, name))
    full = LowStatePacket.decode(data)
    np.testing.assert_array_equal(full.imu.rpy, base.imu.rpy)
    np.testing.assert_array_equal(full.motor_state.ddq, base.motor_state.ddq)
    np.testing.assert_array_equal(full.bms.cell_vol, base.bms.cell_vol)
    assert data == LowStatePacket.from_low_state(state, base).encode()


def test_batch_decode_equals_single_packets_and_flags_bad_ones():
    rng = np.random.default_rng(6)
    packets = [random_state_packet(rng) for _ in range(8)]
    data = bytearray(b"".join(p.encode() for p in packets))
    values = LOW_STATE.decode_batch(bytes(data))
    for packet, rec in zip(packets, values):
        assert LowStatePacket.from_values(rec).encode() == packet.encode()
    assert LOW_STATE.encode_batch(values).tobytes() == bytes(data)
    data[3 * 807 + 100] ^= 0x10
    assert LOW_STATE.valid(bytes(data)).tolist() == [i != 3 for i in range(8)]
    with pytest.raises(CrcError, match="packet 3"):
        LOW_STATE.decode_batch(bytes(data))


def test_batch_encode_names_packet_and_motor_of_a_bad_value():
    values = LOW_CMD.zeros(5)
    values["motor_cmd"]["kp"][2, 9] = 5000.0
    with pytest.raises(BadValueError, match=r"packet 2: LowCmd.motorCmd\[9\].Kp: value 5000.0"):
        LOW_CMD.encode_batch(values)


def test_packet_dataclass_fields_match_values_dtype_names():
    def names(cls):
        nested = nested_packet_types(cls)
        out = []
        for f in dataclasses.fields(cls):
            out.append((f.name, names(nested[f.name])) if f.name in nested else f.name)
        return out

    def dtype_names(dtype):
        return [
            (n, dtype_names(dtype.fields[n][0].base)) if dtype.fields[n][0].base.names else n
            for n in dtype.names
        ]

    assert sorted(map(str, names(LowCmdPacket))) == sorted(
        map(str, dtype_names(LOW_CMD.values_dtype))
    )
    assert sorted(map(str, names(LowStatePacket))) == sorted(
        map(str, dtype_names(LOW_STATE.values_dtype))
    )


def test_packet_integer_field_out_of_range_is_rejected():
    with pytest.raises(BadValueError, match=r"LowStatePacket.motor_state.temperature\[3\]"):
        packet = LowStatePacket()
        packet.motor_state.temperature = np.full(20, 5, dtype=np.int64)
        packet.motor_state.temperature[3] = 200
        packet.encode()
    with pytest.raises(BadValueError, match="band_width"):
        LowCmdPacket(band_width=70000).encode()


def test_wireless_remote_buttons_and_axes_round_trip():
    remote = WirelessRemote.with_buttons("L2", "A", "left", lx=0.5, ry=-0.25, l2=1.0)
    data = remote.encode()
    assert len(data) == 40 and struct.unpack_from("<H", data, 2)[0] == (1 << 5) | (1 << 8) | (
        1 << 15
    )
    back = decode_wireless_remote(data)
    assert back == remote
    assert back.pressed_buttons == ("L2", "A", "left")
    assert back.pressed("A") and not back.pressed("B")
    assert struct.unpack_from("<5f", data, 4) == (0.5, 0.0, -0.25, 1.0, 0.0)


def test_state_with_nan_or_bad_quaternion_decodes_as_packet_but_not_as_low_state():
    packet = LowStatePacket()
    values = packet.to_values()
    values["motor_state"]["q"][5] = 1.0
    raw = bytearray(LOW_STATE.encode_batch(values).tobytes())
    struct.pack_into("<f", raw, 75 + 5 * 32 + 1, float("nan"))
    struct.pack_into("<I", raw, 803, crc32(raw))
    assert np.isnan(LowStatePacket.decode(bytes(raw)).motor_state.q[5])
    with pytest.raises(BadValueError, match=r"LowState.q\[5\]: value nan"):
        LowStateDecoder().decode(bytes(raw))
    with pytest.raises(BadValueError, match="quaternion: norm 0.0000"):
        LowStatePacket(imu=Imu(quaternion=np.zeros(4))).low_state()


# ---------------------------------------------------------------- fuzzing


def decoders():
    return [
        LowCmdPacket.decode,
        LowStatePacket.decode,
        LowStateDecoder().decode,
        LowCmdDecoder().decode,
        decode_wireless_remote,
        LOW_CMD.decode_batch,
        LOW_STATE.decode_batch,
        lambda b: LOW_STATE.decode_batch(b, verify=False),
    ]


@pytest.mark.filterwarnings("error")
@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=0, max_size=2000))
def test_decoding_arbitrary_bytes_raises_only_protocol_error(data):
    for decode in decoders():
        try:
            decode(data)
        except ProtocolError:
            pass


def _with_valid_header_and_crc(body: bytes, length: int) -> bytes:
    raw = bytearray(body.ljust(length, b"\0")[:length])
    raw[0:3] = b"\xfe\xef\xff"
    struct.pack_into("<I", raw, length - 4, crc32(raw))
    return bytes(raw)


@pytest.mark.filterwarnings("error")
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(min_size=807, max_size=807))
def test_crc_valid_random_bytes_decode_or_raise_protocol_error(body):
    for length, decode in (
        (807, LowStateDecoder().decode),
        (807, lambda b: LowStatePacket.decode(b).low_state()),
        (614, LowCmdDecoder().decode),
        (614, lambda b: LowCmdPacket.decode(b).motor_command()),
    ):
        data = _with_valid_header_and_crc(body, length)
        try:
            result = decode(data)
        except ProtocolError:
            continue
        result.validate()  # whatever decodes is a valid controller-side object


finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(
    q=st.lists(finite32, min_size=12, max_size=12),
    tau=st.lists(st.floats(-128.0, 127.984375, width=32), min_size=12, max_size=12),
    kp=st.lists(st.floats(0.0, 1023.96875, width=32), min_size=12, max_size=12),
    kd=st.lists(st.floats(0.0, 2047.9375, width=32), min_size=12, max_size=12),
    mode=st.lists(st.sampled_from([0, 10]), min_size=12, max_size=12),
)
def test_random_valid_commands_round_trip(q, tau, kp, kd, mode):
    cmd = MotorCommand(
        tau=np.array(tau),
        q=np.array(q),
        dq=np.array(q[::-1]),
        kp=np.array(kp),
        kd=np.array(kd),
        mode=np.array(mode, dtype=np.uint8),
    )
    data = LowCmdEncoder().encode_bytes(cmd)
    back = LowCmdPacket.decode(data).motor_command()
    np.testing.assert_array_equal(back.q, cmd.q)
    np.testing.assert_array_equal(back.tau, np.trunc(cmd.tau * 256) / 256)
    np.testing.assert_array_equal(back.kd, np.trunc(cmd.kd * 16) / 16)
    assert LowCmdPacket.from_motor_command(back).encode() == data


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_valid_state_packets_round_trip(seed):
    packet = random_state_packet(np.random.default_rng(seed))
    data = packet.encode()
    assert LowStatePacket.decode(data).encode() == data
    assert LowStatePacket.from_low_state(LowStateDecoder().decode(data), packet).encode() == data


# ---------------------------------------------------------------- against the SDK (real peer)

sdk = pytest.importorskip(
    "unitree_legged_sdk.robot_interface",
    reason="the unitree-legged-sdk wheel exists for CPython 3.11 on x86_64 only",
)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def sdk_link():
    """The SDK as a client on loopback, and a plain socket playing the robot."""
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.settimeout(1.0)
    client_port = free_udp_port()
    udp = sdk.UDP(0xFF, client_port, "127.0.0.1", robot.getsockname()[1])
    yield udp, robot, ("127.0.0.1", client_port)
    robot.close()


def sdk_recv(udp) -> int:
    """Calls the SDK's non-blocking Recv until a datagram was consumed (-1 = nothing yet)."""
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        result = udp.Recv()
        if result != -1:
            return result
        time.sleep(0.0005)
    return -1


def sdk_command(udp, cmd: MotorCommand, packet: LowCmdPacket | None = None):
    """An SDK LowCmd after InitCmdData with cmd's slots 0..11 (and packet's other fields)."""
    low = sdk.LowCmd()
    udp.InitCmdData(low)
    if packet is not None:
        low.SN, low.version = packet.sn.tolist(), packet.version.tolist()
        low.bandWidth, low.frameReserve, low.reserve = (
            packet.band_width,
            packet.frame_reserve,
            packet.reserve,
        )
        low.bms.off, low.bms.reserve = packet.bms.off, packet.bms.reserve.tolist()
        low.wirelessRemote = list(packet.wireless_remote)
        for i in range(wire.NUM_MOTOR_SLOTS):
            low.motorCmd[i].reserve = packet.motor_cmd.reserve[i].tolist()
    for i in range(NUM_MOTORS):
        m = low.motorCmd[i]  # a live reference: attribute writes stick
        m.mode, m.q, m.dq = int(cmd.mode[i]), float(cmd.q[i]), float(cmd.dq[i])
        m.tau, m.Kp, m.Kd = float(cmd.tau[i]), float(cmd.kp[i]), float(cmd.kd[i])
    return low


def test_encoded_low_cmd_bytes_equal_the_sdk_bytes_for_random_commands(sdk_link):
    udp, robot, _ = sdk_link
    rng = np.random.default_rng(7)
    for n in range(150):
        cmd = random_command(rng)
        packet = None
        if n % 3 == 0:  # also every other field, with random values
            packet = LowCmdPacket(
                sn=rng.integers(0, 2**32, 2, dtype=np.uint32),
                version=rng.integers(0, 2**32, 2, dtype=np.uint32),
                band_width=int(rng.integers(0, 2**16)),
                frame_reserve=int(rng.integers(0, 256)),
                reserve=int(rng.integers(0, 2**32)),
                bms=BmsCmd(off=int(rng.integers(0, 256)), reserve=rng.integers(0, 256, 3)),
                wireless_remote=rng.integers(0, 256, 40, dtype=np.uint8).tobytes(),
            )
            packet.motor_cmd.reserve[...] = rng.integers(0, 2**32, (20, 3), dtype=np.uint32)
        udp.SetSend(sdk_command(udp, cmd, packet))
        assert udp.Send() == 614
        theirs, _ = robot.recvfrom(2048)
        ours = LowCmdEncoder(packet).encode_bytes(cmd)
        assert ours == theirs, f"command {n} differs at bytes {_diff(ours, theirs)}"


def _diff(a: bytes, b: bytes) -> list[int]:
    return [i for i, (x, y) in enumerate(zip(a, b)) if x != y][:10]


def test_encoded_low_state_is_accepted_by_the_sdk_and_decodes_to_the_same_fields(sdk_link):
    udp, robot, client = sdk_link
    rng = np.random.default_rng(8)
    for _ in range(40):
        packet = random_state_packet(rng)
        robot.sendto(packet.encode(), client)
        assert sdk_recv(udp) == 0
        got = sdk.LowState()
        udp.GetRecv(got)
        assert bytes(got.head) == packet.head and got.levelFlag == packet.level_flag
        assert got.frameReserve == packet.frame_reserve and got.bandWidth == packet.band_width
        assert got.SN == packet.sn.tolist() and got.version == packet.version.tolist()
        imu = packet.imu
        for name in ("quaternion", "gyroscope", "accelerometer", "rpy"):
            assert getattr(got.imu, name) == getattr(imu, name).tolist(), name
        assert got.imu.temperature == imu.temperature
        m = packet.motor_state
        for i in range(wire.NUM_MOTOR_SLOTS):
            ms = got.motorState[i]
            assert (ms.mode, ms.q, ms.dq, ms.ddq) == (m.mode[i], m.q[i], m.dq[i], m.ddq[i])
            assert (ms.tauEst, ms.q_raw, ms.dq_raw) == (m.tau_est[i], m.q_raw[i], m.dq_raw[i])
            assert (ms.ddq_raw, ms.temperature) == (m.ddq_raw[i], m.temperature[i])
            assert ms.reserve == m.reserve[i].tolist()
        b = packet.bms
        assert (got.bms.version_h, got.bms.version_l, got.bms.bms_status, got.bms.SOC) == (
            b.version_h,
            b.version_l,
            b.bms_status,
            b.soc,
        )
        assert (got.bms.current, got.bms.cycle) == (b.current, b.cycle)
        assert got.bms.BQ_NTC == b.bq_ntc.tolist() and got.bms.MCU_NTC == b.mcu_ntc.tolist()
        assert got.bms.cell_vol == b.cell_vol.tolist()
        assert got.footForce == packet.foot_force.tolist()
        assert got.footForceEst == packet.foot_force_est.tolist()
        assert (got.tick, got.reserve) == (packet.tick, packet.reserve)
        assert bytes(got.wirelessRemote) == packet.wireless_remote


def test_low_state_with_a_flipped_bit_fails_crc_in_the_sdk_and_in_ours(sdk_link):
    udp, robot, client = sdk_link
    data = bytearray(random_state_packet(np.random.default_rng(9)).encode())
    data[400] ^= 0x04
    robot.sendto(bytes(data), client)
    assert sdk_recv(udp) == -3  # the SDK's CRC-error return
    with pytest.raises(CrcError):
        LowStateDecoder().decode(bytes(data))


def test_sdk_decodes_our_low_state_from_a_low_state_like_ours(sdk_link):
    udp, robot, client = sdk_link
    state = LowState(
        quaternion=np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2]),
        gyroscope=np.array([0.1, -0.2, 0.3]),
        accelerometer=np.array([0.0, 0.2, 9.81]),
        q=np.linspace(-1, 1, 12),
        dq=np.linspace(3, -3, 12),
        tau_est=np.linspace(-20, 20, 12),
        foot_force=np.array([10.0, 200.0, 0.0, 35.7]),
        tick=123456,
        wireless_remote=WirelessRemote.with_buttons("R1", lx=0.3).encode(),
    )
    robot.sendto(bytes(LowStateEncoder().encode(state)), client)
    assert sdk_recv(udp) == 0
    got = sdk.LowState()
    udp.GetRecv(got)
    np.testing.assert_array_equal(got.imu.quaternion, state.quaternion.astype(np.float32))
    np.testing.assert_array_equal(
        [got.motorState[i].q for i in range(12)], state.q.astype(np.float32)
    )
    np.testing.assert_array_equal(
        [got.motorState[i].tauEst for i in range(12)], np.trunc(state.tau_est * 256) / 256
    )
    assert got.footForce == [10, 200, 0, 35] and got.tick == 123456
    assert decode_wireless_remote(bytes(got.wirelessRemote)).pressed_buttons == ("R1",)
