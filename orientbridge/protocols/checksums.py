"""Checksums more than one protocol uses: the NMEA-style XOR of VectorNav and the text lines."""

from __future__ import annotations


def _fold_steps(width: int) -> tuple[tuple[int, int], ...]:
    steps = []
    while width > 1:
        half = (width + 1) >> 1
        steps.append((half << 3, (1 << (half << 3)) - 1))
        width = half
    return tuple(steps)


_FOLDS = [_fold_steps(width) for width in range(257)]


def xor8(data: bytes | bytearray) -> int:
    """The XOR of all bytes of ``data`` (the NMEA-style 8-bit checksum), 0 for no bytes.

    Folds the bytes as one big integer in halves, which is much faster in CPython than a loop
    over the bytes.
    """
    value = int.from_bytes(data, "little")
    width = len(data)
    for shift, mask in _FOLDS[width] if width <= 256 else _fold_steps(width):
        value = (value & mask) ^ (value >> shift)
    return value
