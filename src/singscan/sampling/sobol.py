"""Scrambled Sobol' points by direct indexing, the same points as
``scipy.stats.qmc.Sobol(d, scramble=True, seed=seed)`` without importing
``scipy.stats`` (~0.9 s, most of it building the docstrings of its
distributions).

Point ``i`` of the sequence is ``shift ⊕ ⨁_{k : bit k of gray(i) set} v_k``
(Antonov–Saleev, ``gray(i) = i ⊕ (i >> 1)``), in 30-bit fixed point, with
Joe & Kuo's direction numbers (the table scipy ships as data) and Owen's
linear matrix scramble plus a digital shift (LMS + shift) drawn exactly as
scipy draws them.  Indexing directly makes every chunk a pure function of its
start, with no engine to keep or fast-forward; the tests compare with scipy.
"""

from __future__ import annotations

from functools import cache

import numpy as np

#: Bits of the fixed-point coordinates (scipy's default).
BITS = 30


@cache
def _direction_table() -> tuple[np.ndarray, np.ndarray]:
    """``(poly, vinit)``: primitive polynomials and initial direction numbers."""
    import importlib.util
    from pathlib import Path

    # scipy.stats is not imported: only its package directory is located.
    spec = importlib.util.find_spec("scipy.stats")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("scipy.stats is not installed")
    path = Path(list(spec.submodule_search_locations)[0]) / "_sobol_direction_numbers.npz"
    with np.load(path) as table:
        return table["poly"].astype(np.int64), table["vinit"].astype(np.int64)


@cache
def _direction_numbers(d: int) -> np.ndarray:
    """``(d, BITS)`` unscrambled direction numbers ``v[j, k]`` (integers < 2^BITS).

    Kept in the on-disk cache (:mod:`singscan._util.cache`): reading scipy's table (a
    0.6 MB archive, and locating it imports scipy) costs more than a small sweep's
    sampling.  The table is Joe & Kuo's published one, fixed for every version.
    """
    import singscan._util.cache as disk

    return disk.cached("sobol", f"{d},{BITS}".encode(), lambda: _compute_directions(d))


def _compute_directions(d: int) -> np.ndarray:
    poly, vinit = _direction_table()
    if d > poly.shape[0]:
        raise ValueError(f"d must be at most {poly.shape[0]}, got {d}")
    v = np.zeros((d, BITS), dtype=np.int64)
    if d == 0:
        return v
    v[0, :] = 1
    for j in range(1, d):
        p = int(poly[j])
        m = p.bit_length() - 1
        v[j, :m] = vinit[j, :m]
        for k in range(m, BITS):
            new = int(v[j, k - m])
            pow2 = 1
            for i in range(m):
                pow2 <<= 1
                if (p >> (m - 1 - i)) & 1:
                    new ^= pow2 * int(v[j, k - i - 1])
            v[j, k] = new
    # Column k carries weight 2^(BITS-1-k).
    return v * (1 << np.arange(BITS - 1, -1, -1, dtype=np.int64))


@cache
def scrambled(d: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(v, shift)``: scrambled direction numbers ``(d, BITS)`` and the digital
    shift ``(d,)`` of the sequence with this seed (scipy's draw order)."""
    v = _direction_numbers(d)
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2, size=(d, BITS), dtype=np.uint32).astype(np.int64)
    shift = bits @ (1 << np.arange(BITS, dtype=np.int64))
    ltm = np.tril(rng.integers(0, 2, size=(d, BITS, BITS), dtype=np.uint32).astype(np.int64))
    ltm[:, np.arange(BITS), np.arange(BITS)] = 1
    # Row p of L as an integer, its column c at bit BITS-1-c; bit b of the
    # scrambled number is the parity of (row BITS-1-b of L) & v (binary dot product).
    weights = 1 << np.arange(BITS - 1, -1, -1, dtype=np.int64)
    rows = ltm @ weights  # (d, BITS): row p of each L
    out = np.zeros_like(v)
    for b in range(BITS):
        row = rows[:, BITS - 1 - b][:, None]  # (d, 1)
        parity = _popcount(row & v) & 1
        out |= parity << b
    return out, shift


def _popcount(x: np.ndarray) -> np.ndarray:
    x = x - ((x >> 1) & 0x5555555555555555)
    x = (x & 0x3333333333333333) + ((x >> 2) & 0x3333333333333333)
    x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0F
    return (x * 0x0101010101010101) >> 56 & 0xFF


def points(d: int, seed: int, start: int, stop: int) -> np.ndarray:
    """Points ``start … stop-1`` of the scrambled sequence, in ``[0, 1)^d``.

    Args:
        d: dimension (≥ 1).
        seed: seed of the scramble (as scipy's ``seed=``).
        start: index of the first point (≥ 0).
        stop: one past the last point (``start ≤ stop ≤ 2^BITS``).

    Returns:
        ``(stop - start, d)`` float64 points.

    Raises:
        ValueError: an index range outside ``[0, 2^BITS]``.
    """
    if not 0 <= start <= stop <= 1 << BITS:
        raise ValueError(f"start, stop must satisfy 0 ≤ start ≤ stop ≤ 2^{BITS}")
    v, shift = scrambled(d, seed)
    n = stop - start
    # The first point directly, then x_i = x_{i-1} ⊕ v_{ctz(i)}, since
    # gray(i) ⊕ gray(i - 1) = 2^ctz(i): per coordinate, a gather and one
    # cumulative XOR over contiguous uint32.
    gray = start ^ (start >> 1)
    first = shift.copy()
    for k in range(BITS):
        if (gray >> k) & 1:
            first ^= v[:, k]
    i = np.arange(start, stop, dtype=np.int64)
    ctz = _CTZ37[(i & -i) % 37]  # 2^k mod 37 is distinct for k < 36
    table = v.astype(np.uint32)
    x = np.empty((d, n), dtype=np.uint32)
    for j in range(d):
        np.take(table[j], ctz, out=x[j])
        if n:
            x[j, 0] = first[j]
        np.bitwise_xor.accumulate(x[j], out=x[j])
    return np.ascontiguousarray(x.T * (1.0 / (1 << BITS)))


_CTZ37 = np.zeros(37, dtype=np.intp)
for _k in range(36):
    _CTZ37[(1 << _k) % 37] = _k
