"""Compiled (numba) parsing of plain numeric CSV rows, for long trajectory files.

Used by :class:`singscan.trajectory.csv_rows.TrajectoryFile` only when numba is
loaded in the process already (a long path loads it for its kernels), and
only for text in the strict form ``[blanks] number [blanks]`` per cell, one
delimiter byte between cells, ``\\n`` (or ``\\r\\n``) after each row, where a
number is ``[+-] digits [. digits] [(e|E) [+-] digits]``.  Anything else --
a quote, a comment or blank line, a ragged row, an empty cell, any other
byte -- makes :func:`parse_rows` report failure and the caller reads the
text the usual way, so errors still name their line.

Exactness.  A number is accepted only when its significant digits form an
integer ``m < 2⁵³`` and its decimal exponent ``e`` has ``|e| ≤ 22``: then
``m`` and ``10^|e|`` are exact doubles and the single IEEE product or
quotient ``m·10^e`` is the correctly rounded value of the decimal, which is
what Python's ``float`` returns (the fast path of every correct ``strtod``).
Other numbers (more digits, larger exponents) fail the parse and are read by
the usual reader.  So the values are bit for bit those of ``float(cell)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: 10^k for k = 0 … 22, each exactly representable as a double.
POW10 = np.array([10.0**k for k in range(23)])
#: Integers up to this are exact doubles.
EXACT = 2**53


@njit(cache=True)
def _parse(buf, delim, width, pow10, out):  # pragma: no cover - compiled
    """Rows of ``buf`` (uint8) into ``out`` (rows, width); returns the rows
    parsed, or -1 - (row) at the first row outside the strict form."""
    n = buf.size
    i = 0
    row = 0
    while i < n:
        if row >= out.shape[0]:
            return -1 - row
        for col in range(width):
            while i < n and (buf[i] == 32 or buf[i] == 9):
                i += 1
            neg = False
            if i < n and (buf[i] == 43 or buf[i] == 45):
                neg = buf[i] == 45
                i += 1
            m = 0
            digits = 0
            scale = 0
            big = False
            while i < n and 48 <= buf[i] <= 57:
                if m >= 100_000_000_000_000_000:
                    big = True
                else:
                    m = m * 10 + (buf[i] - 48)
                digits += 1
                i += 1
            if i < n and buf[i] == 46:
                i += 1
                while i < n and 48 <= buf[i] <= 57:
                    if m >= 100_000_000_000_000_000:
                        big = True
                    else:
                        m = m * 10 + (buf[i] - 48)
                        scale -= 1
                    digits += 1
                    i += 1
            if digits == 0 or big:
                return -1 - row
            if i < n and (buf[i] == 101 or buf[i] == 69):
                i += 1
                eneg = False
                if i < n and (buf[i] == 43 or buf[i] == 45):
                    eneg = buf[i] == 45
                    i += 1
                e = 0
                ed = 0
                while i < n and 48 <= buf[i] <= 57:
                    if e < 10_000:
                        e = e * 10 + (buf[i] - 48)
                    ed += 1
                    i += 1
                if ed == 0:
                    return -1 - row
                scale += -e if eneg else e
            if m >= 9_007_199_254_740_992:
                return -1 - row
            if m == 0:
                v = 0.0
            elif scale >= 0:
                if scale > 22:
                    return -1 - row
                v = float(m) * pow10[scale]
            else:
                if scale < -22:
                    return -1 - row
                v = float(m) / pow10[-scale]
            out[row, col] = -v if neg else v
            while i < n and (buf[i] == 32 or buf[i] == 9):
                i += 1
            if col < width - 1:
                if i >= n or buf[i] != delim:
                    return -1 - row
                i += 1
        if i < n and buf[i] == 13:
            i += 1
            if i >= n or buf[i] != 10:
                return -1 - row
        if i < n:
            if buf[i] != 10:
                return -1 - row
            i += 1
        row += 1
    return row


def parse_rows(data: bytes, delimiter: str, width: int, rows: int) -> np.ndarray | None:
    """The ``(rows, width)`` values of ``rows`` complete lines of ``data``, or
    ``None`` when a line is not in the strict form (see the module docstring).

    Args:
        data: ASCII text of exactly ``rows`` lines (the last ``\\n`` optional).
        delimiter: the one-character cell delimiter.
        width: cells per row.
        rows: lines in ``data``.
    """
    d = delimiter.encode()
    if len(d) != 1 or rows == 0:
        return None
    out = np.empty((rows, width))
    got = _parse(np.frombuffer(data, dtype=np.uint8), d[0], width, POW10, out)
    return out if got == rows else None
