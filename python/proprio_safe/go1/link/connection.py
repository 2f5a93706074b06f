"""UDP link of the Go1 low-level protocol, for either end.

:class:`Go1Connection` is the controller (client) side, as the SDK's ``UDP(0xff, 8080,
"192.168.123.10", 8007)``: it binds the local port and connect()s to the robot, so the kernel
delivers only the robot's datagrams; it sends LowCmd and receives LowState.
:class:`RobotSideConnection` plays the robot (for the emulator): it binds 8007, receives LowCmd
from any address and replies LowState to the address the newest valid command came from.

Both sockets are non-blocking. ``recv_latest()`` drains every queued datagram, checks each
(length, head and level flag, CRC, values, and for states the tick), counts and drops the bad
ones, and never raises. :class:`LinkCounters` holds the counts.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from typing import Iterator, Optional, Tuple

from ...lowlevel import LowState, MotorCommand
from ..protocol.codec import LowCmdDecoder, LowCmdEncoder, LowStateDecoder, LowStateEncoder
from ..protocol.packets import LowCmdPacket, LowStatePacket
from ..protocol.wire import BadHeadError, BadLengthError, CrcError, ProtocolError

DEFAULT_ROBOT_IP = "192.168.123.10"
DEFAULT_ROBOT_PORT = 8007
DEFAULT_LOCAL_PORT = 8080

Address = Tuple[str, int]

_RX_BYTES = 4096  # larger than any Go1 packet; longer datagrams are cut and fail the length check
_TICK_MODULO = 2**32


@dataclass
class LinkCounters:
    """Datagram counts of one link since it was opened.

    Attributes:
        sent: datagrams sent.
        send_errors: sends the kernel refused (unreachable peer, full buffer, ...).
        received: datagrams read from the socket.
        accepted: datagrams that passed every check.
        bad_length: wrong size.
        bad_head: head bytes not FE EF, or level flag not 0xFF.
        crc_errors: CRC mismatch.
        bad_value: CRC-valid but unusable values (non-finite, negative gain, non-unit quaternion).
        stale: states whose tick is older than the newest accepted one.
        duplicated: states whose tick equals the newest accepted one.
        lost: states missing between accepted ones, estimated from tick gaps and
            ``tick_step_ms`` (a gap of n steps counts n - 1).
        resyncs: times the tick was re-based after ``stale_resync`` stale states in a row
            (the robot restarted its clock).
        unreachable: ICMP port-unreachable reports (nobody listening at the peer).
        socket_errors: other socket errors while receiving.
    """

    sent: int = 0
    send_errors: int = 0
    received: int = 0
    accepted: int = 0
    bad_length: int = 0
    bad_head: int = 0
    crc_errors: int = 0
    bad_value: int = 0
    stale: int = 0
    duplicated: int = 0
    lost: int = 0
    resyncs: int = 0
    unreachable: int = 0
    socket_errors: int = 0

    def count_rejection(self, error: ProtocolError) -> None:
        """Counts a rejected datagram under the counter for its error class."""
        if isinstance(error, BadLengthError):
            self.bad_length += 1
        elif isinstance(error, BadHeadError):
            self.bad_head += 1
        elif isinstance(error, CrcError):
            self.crc_errors += 1
        else:  # BadValueError, the only other ProtocolError a decoder raises
            self.bad_value += 1


class _UdpLink:
    """A non-blocking UDP socket with a preallocated receive buffer and counters."""

    def __init__(self, local: Address, peer: Optional[Address], max_drain: int) -> None:
        if max_drain < 1:
            raise ValueError(f"max_drain: {max_drain} (expected >= 1 datagrams per call)")
        self.counters = LinkCounters()
        self._max_drain = int(max_drain)
        self._rx = bytearray(_RX_BYTES)
        self._rx_view = memoryview(self._rx)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind(local)
            if peer is not None:
                self._sock.connect(peer)
            self._sock.setblocking(False)
        except OSError as exc:
            self._sock.close()
            raise OSError(f"cannot open UDP {local} -> {peer}: {exc}") from exc

    @property
    def local_address(self) -> Address:
        """(ip, port) the socket is bound to (the port is the real one when 0 was asked)."""
        return self._sock.getsockname()

    def fileno(self) -> int:
        """The socket's file descriptor (for select/poll)."""
        return self._sock.fileno()

    def close(self) -> None:
        """Closes the socket."""
        self._sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _datagrams(self) -> Iterator[tuple[memoryview, Address]]:
        """Yields queued datagrams (a view into the receive buffer, valid until the next one)."""
        for _ in range(self._max_drain):
            try:
                n, address = self._sock.recvfrom_into(self._rx)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:
                self.counters.unreachable += 1
                continue
            except OSError:
                self.counters.socket_errors += 1
                return
            self.counters.received += 1
            yield self._rx_view[:n], address

    def _send(self, data: memoryview | bytes, address: Optional[Address] = None) -> bool:
        try:
            if address is None:
                self._sock.send(data)
            else:
                self._sock.sendto(data, address)
        except OSError:
            self.counters.send_errors += 1
            return False
        self.counters.sent += 1
        return True


class Go1Connection(_UdpLink):
    """Controller side of the link: sends LowCmd to the robot, receives its LowState.

    Args:
        robot_ip, robot_port: the robot (default 192.168.123.10:8007).
        local_port: port to bind (default 8080; 0 picks a free one).
        local_ip: address to bind (default all interfaces).
        tick_step_ms: expected tick increment between consecutive states, ms, used to count
            ``lost`` (default 2, one state per 2 ms control tick).
        stale_resync: after this many stale states in a row, the next one is accepted as the
            new time base (the robot's clock restarted).
        base_command: packet for every LowCmd field a MotorCommand does not carry (default
            ``InitCmdData`` with zero SN, version and bandWidth).
        max_drain: most datagrams read per ``recv_latest`` call.

    Attributes:
        latest: the newest accepted state, or None.
        latest_tick: its tick (ms), or None.
        counters: :class:`LinkCounters`.
    """

    def __init__(
        self,
        robot_ip: str = DEFAULT_ROBOT_IP,
        robot_port: int = DEFAULT_ROBOT_PORT,
        local_port: int = DEFAULT_LOCAL_PORT,
        *,
        local_ip: str = "0.0.0.0",
        tick_step_ms: int = 2,
        stale_resync: int = 100,
        base_command: LowCmdPacket | None = None,
        max_drain: int = 256,
    ) -> None:
        if tick_step_ms < 1 or stale_resync < 1:
            raise ValueError(
                f"tick_step_ms {tick_step_ms}, stale_resync {stale_resync} (expected both >= 1)"
            )
        super().__init__((local_ip, local_port), (robot_ip, robot_port), max_drain)
        self.encoder = LowCmdEncoder(base_command)
        self._decoder = LowStateDecoder()
        self._tick_step = int(tick_step_ms)
        self._stale_resync = int(stale_resync)
        self._stale_run = 0
        self.latest: LowState | None = None
        self.latest_tick: int | None = None
        self._latest_bytes: bytes | None = None

    def send(self, cmd: MotorCommand) -> bool:
        """Encodes and sends ``cmd``; False if the kernel refused the datagram.

        Raises BadValueError (from the encoder) for a command the wire cannot carry.
        """
        return self._send(self.encoder.encode(cmd))

    def send_packet(self, packet: LowCmdPacket) -> bool:
        """Sends a complete LowCmd; False if the kernel refused the datagram."""
        return self._send(packet.encode())

    def recv_latest(self) -> LowState | None:
        """Drains the socket; returns the newest valid state that arrived during this call,
        or None if none did. Never raises; rejected datagrams are counted."""
        newest = None
        for data, _ in self._datagrams():
            try:
                self._decoder.load(data)
                tick = self._decoder.tick
                if not self._tick_is_new(tick):
                    continue
                state = self._decoder.low_state()
            except ProtocolError as error:
                self.counters.count_rejection(error)
                continue
            self._accept_tick(tick)
            self.counters.accepted += 1
            self.latest = newest = state
            self._latest_bytes = bytes(data)
        return newest

    def latest_packet(self) -> LowStatePacket | None:
        """The newest accepted state with every field (rpy, temperatures, bms, ...), or None."""
        if self._latest_bytes is None:
            return None
        return LowStatePacket.decode(self._latest_bytes, verify=False)

    def _tick_is_new(self, tick: int) -> bool:
        """Classifies a CRC-valid state's tick; counts stale and duplicated ones."""
        if self.latest_tick is None:
            return True
        ahead = (tick - self.latest_tick) % _TICK_MODULO
        if ahead == 0:
            self.counters.duplicated += 1
            return False
        if ahead < _TICK_MODULO // 2:
            return True
        self._stale_run += 1
        if self._stale_run > self._stale_resync:
            self.counters.resyncs += 1
            self.latest_tick = None
            return True
        self.counters.stale += 1
        return False

    def _accept_tick(self, tick: int) -> None:
        if self.latest_tick is not None:
            ahead = (tick - self.latest_tick) % _TICK_MODULO
            self.counters.lost += max(ahead // self._tick_step - 1, 0)
        self.latest_tick = tick
        self._stale_run = 0


class RobotSideConnection(_UdpLink):
    """Robot side of the link (for an emulator): receives LowCmd, replies LowState.

    Args:
        local_port: port to bind (default 8007; 0 picks a free one).
        local_ip: address to bind (default all interfaces).
        base_state: packet for every LowState field a LowState does not carry (rpy,
            temperatures, bms, ...; default zeros with head, level flag, unit quaternion).
        max_drain: most datagrams read per ``recv_latest`` call.

    Attributes:
        peer: address of the newest valid command (where states go), or None.
        latest: the newest valid command, or None.
        counters: :class:`LinkCounters` (a LowCmd has no tick, so stale/duplicated/lost stay 0).
    """

    def __init__(
        self,
        local_port: int = DEFAULT_ROBOT_PORT,
        *,
        local_ip: str = "0.0.0.0",
        base_state: LowStatePacket | None = None,
        max_drain: int = 256,
    ) -> None:
        super().__init__((local_ip, local_port), None, max_drain)
        self.encoder = LowStateEncoder(base_state)
        self._decoder = LowCmdDecoder()
        self.peer: Address | None = None
        self.latest: MotorCommand | None = None
        self._latest_bytes: bytes | None = None

    def recv_latest(self) -> MotorCommand | None:
        """Drains the socket; returns the last valid command that arrived during this call, or
        None. Never raises; rejected datagrams are counted."""
        newest = None
        for data, address in self._datagrams():
            try:
                command = self._decoder.decode(data)
            except ProtocolError as error:
                self.counters.count_rejection(error)
                continue
            self.counters.accepted += 1
            self.latest = newest = command
            self.peer = address
            self._latest_bytes = bytes(data)
        return newest

    def latest_packet(self) -> LowCmdPacket | None:
        """The newest valid command with every field, or None."""
        if self._latest_bytes is None:
            return None
        return LowCmdPacket.decode(self._latest_bytes, verify=False)

    def send_state(self, state: LowState) -> bool:
        """Encodes ``state`` and sends it to :attr:`peer`; False if there is no peer yet or the
        kernel refused the datagram. Raises BadValueError for a state the wire cannot carry."""
        if self.peer is None:
            return False
        return self._send(self.encoder.encode(state), self.peer)

    def send_state_packet(self, packet: LowStatePacket) -> bool:
        """Sends a complete LowState to :attr:`peer`; False if there is no peer yet."""
        if self.peer is None:
            return False
        return self._send(packet.encode(), self.peer)
