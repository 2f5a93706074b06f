"""Typed views of runs of consecutive fields inside one record buffer of a packed structured
dtype, so that a block of same-typed columns is written with one numpy assignment."""

from __future__ import annotations

import numpy as np

from ..protocol.wire import subfield


def field_block(buffer: bytearray, dtype: np.dtype, first: str, last: str) -> np.ndarray:
    """A flat view of the fields ``first`` .. ``last`` of ``dtype`` in ``buffer``.

    Every field of the run must have the same base type and follow the previous one without a
    gap (ValueError otherwise); the view has one element per scalar of the run."""
    names = list(dtype.names or ())
    run = names[names.index(first) : names.index(last) + 1]
    base, start = subfield(dtype, first)
    base = base.base
    end = start
    for name in run:
        sub, offset = subfield(dtype, name)
        if sub.base != base or offset != end:
            raise ValueError(f"fields {first}..{last}: {name} breaks the run of {base} fields")
        end = offset + sub.itemsize
    return np.ndarray(((end - start) // base.itemsize,), base, buffer=buffer, offset=start)
