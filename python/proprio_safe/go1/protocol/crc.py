"""The CRC of the Go1 low-level packets (the SDK's ``crc32``; docs/go1_facts.md, "Packet CRC").

Algorithm: start 0xFFFFFFFF, polynomial 0x04C11DB7, no reflection, no final XOR, over the packet's
first ``(length >> 2) - 1`` little-endian 32-bit words, each processed MSB first. This equals
CRC-32/MPEG-2 over the bytes with every 4-byte group reversed. The CRC is stored little-endian in
the packet's last 4 bytes.

Three implementations, all equal (tests check them against each other and the test vector):

* :func:`crc32_bitwise` is the literal bit loop of docs/go1_facts.md, "Packet CRC", the reference.
* :func:`crc32` is the per-packet fast path. It uses the identity
  ``mpeg2(data) = bitrev32(zlib.crc32(bitrev8(data)) ^ 0xFFFFFFFF)``: zlib's CRC-32 is the
  reflected form of the same polynomial with the same start value, so reversing the bits of every
  input byte and of the result turns it into the MSB-first CRC. Reversing the bytes in each word
  and then the bits in each byte is a byte translation plus a word byteswap, both done in C.
  About 2 us for 152 or 200 words, against about 100 us for a Python loop over a 256-entry table.
* :func:`crc32_batch` is vectorised with numpy for many packets at once. A CRC is linear over
  GF(2), so for a fixed length it is the XOR of one table entry per byte position (a
  ``length x 256`` table per packet length, built once) and a constant for the start value.
"""

from __future__ import annotations

import array
import functools
import sys
import zlib

import numpy as np

POLYNOMIAL = 0x04C11DB7
INITIAL = 0xFFFFFFFF

_MASK32 = 0xFFFFFFFF
_BIT_REVERSED = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))
_TABLE_256 = tuple(
    functools.reduce(
        lambda c, _: ((c << 1) ^ POLYNOMIAL if c & 0x80000000 else c << 1) & _MASK32,
        range(8),
        b << 24,
    )
    for b in range(256)
)


def crc_words(length: int) -> int:
    """Number of 32-bit words the CRC covers for a packet of ``length`` bytes."""
    return (length >> 2) - 1


def crc32_bitwise(data: bytes | bytearray | memoryview, n_words: int) -> int:
    """The SDK's CRC, bit by bit exactly as docs/go1_facts.md describes it (reference, slow)."""
    covered = bytes(data[: 4 * n_words])
    if len(covered) != 4 * n_words:
        raise ValueError(f"crc32_bitwise: data holds {len(covered)} bytes, expected {4 * n_words}")
    words = memoryview(covered).cast("I")
    crc = INITIAL
    for word in words:
        if sys.byteorder == "big":
            word = int.from_bytes(word.to_bytes(4, "big"), "little")
        for bit in range(31, -1, -1):
            out = (crc >> 31) ^ ((word >> bit) & 1)
            crc = (crc << 1) & _MASK32
            if out:
                crc ^= POLYNOMIAL
    return crc


def crc32(data: bytes | bytearray | memoryview, n_words: int | None = None) -> int:
    """The SDK's CRC of ``data``'s first ``n_words`` words (default: ``crc_words(len(data))``)."""
    if n_words is None:
        n_words = crc_words(len(data))
    covered = bytes(data[: 4 * n_words])
    if len(covered) != 4 * n_words:
        raise ValueError(f"crc32: data holds {len(covered)} bytes, expected {4 * n_words}")
    words = array.array("I", covered.translate(_BIT_REVERSED))
    if sys.byteorder == "little":
        words.byteswap()
    reflected = zlib.crc32(words) ^ _MASK32
    return int.from_bytes(reflected.to_bytes(4, "little").translate(_BIT_REVERSED), "big")


@functools.lru_cache(maxsize=8)
def _position_tables(n_words: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Per-byte-position tables for ``n_words`` words, indexed by wire byte position.

    Returns (flat table of shape (n*256,), row offsets (n,), CRC of n zero bytes from INITIAL).
    """
    n = 4 * n_words
    table = np.array(_TABLE_256, dtype=np.uint32)
    by_stream = np.empty((n, 256), dtype=np.uint32)
    # A byte at stream position n-1 contributes table[b]; each later byte shifts it by 8 bits.
    by_stream[n - 1] = table
    for i in range(n - 2, -1, -1):
        prev = by_stream[i + 1]
        by_stream[i] = (prev << np.uint32(8)) ^ table[prev >> np.uint32(24)]
    k = np.arange(n)
    stream_of_wire = 4 * (k // 4) + 3 - k % 4  # words are processed MSB (last byte) first
    flat = np.ascontiguousarray(by_stream[stream_of_wire]).ravel()
    crc = INITIAL
    for _ in range(n):
        crc = ((crc << 8) & _MASK32) ^ _TABLE_256[crc >> 24]
    return flat, k * 256, crc


def crc32_batch(packets: np.ndarray, n_words: int | None = None) -> np.ndarray:
    """CRCs of many packets at once.

    Args:
        packets: uint8 array of shape (N, length), one packet per row.
        n_words: words covered (default ``crc_words(length)``).

    Returns:
        uint32 array of shape (N,).
    """
    packets = np.asarray(packets)
    if packets.ndim != 2 or packets.dtype != np.uint8:
        raise ValueError(
            f"crc32_batch: packets must be a 2-D uint8 array, got {packets.dtype} {packets.shape}"
        )
    if n_words is None:
        n_words = crc_words(packets.shape[1])
    if 4 * n_words > packets.shape[1]:
        raise ValueError(
            f"crc32_batch: {n_words} words need {4 * n_words} bytes, rows hold {packets.shape[1]}"
        )
    flat, row, zero_crc = _position_tables(n_words)
    covered = packets[:, : 4 * n_words]
    out = np.empty(len(packets), dtype=np.uint32)
    chunk = 1024  # bounds the gathered (chunk, n) temporary to a few MB
    for start in range(0, len(packets), chunk):
        gathered = flat[row + covered[start : start + chunk]]
        out[start : start + chunk] = np.bitwise_xor.reduce(gathered, axis=1)
    return out ^ np.uint32(zero_crc)
