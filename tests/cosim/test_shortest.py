"""The C CSV writer's numbers (:func:`helifmu.cosim.compiled.shortest`, Schubfach): the text Python's
repr gives (the shortest that reads back as the same double) for random bit patterns (subnormals,
huge, tiny, NaN, infinities), random values of the ranges a run has, every power of two and
of ten, and the edge cases; some two million more aimed at the method's cases (every binary
exponent, the neighbours of powers of two and ten, short decimals exactly halfway between two
doubles, integers, the smallest subnormals); the table and the logarithms it is computed with;
and a run's CSV reads back to the same doubles."""
from __future__ import annotations

import math
import random
import struct
from fractions import Fraction

import numpy as np
import pytest

from helifmu.cosim import compiled as loop

pytestmark = pytest.mark.skipif(not loop.available(), reason="the compiled loop cannot be built here")


def _values(seed):
    rng = random.Random(seed)
    xs = [struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0] for _ in range(100000)]
    xs += [rng.uniform(-1, 1) for _ in range(30000)] + [rng.uniform(-1e3, 1e3) for _ in range(30000)]
    xs += [struct.unpack("<d", struct.pack("<Q", rng.getrandbits(52)))[0] for _ in range(10000)]   # subnormals
    xs += [rng.uniform(1, 2) * 10.0 ** rng.randint(-320, 300) for _ in range(20000)]
    return xs


EDGES = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308,
         -1.7976931348623157e308, math.inf, -math.inf, 0.1, 0.2, 0.3, 1 / 3, 1e-4, 1e-5, 9.999999999999999e-05,
         1e15, 1e16, 9999999999999998.0, 1e22, 1e23, 9007199254740993.0, 123.456, 167.0, 9.81, -1.5]


@pytest.mark.parametrize("seed", range(3))
def test_the_same_text_as_repr(seed):
    xs = _values(seed) + EDGES + [2.0 ** e for e in range(-1074, 1024)] + [10.0 ** e for e in range(-323, 309)]
    xs = [x for x in xs if not math.isnan(x)]
    text = loop.csv_lines(np.array(xs).reshape(-1, 1)).decode().splitlines()
    wrong = [(repr(x), s) for x, s in zip(xs, text) if s != repr(x)]
    assert not wrong, wrong[:10]
    assert loop.shortest(math.nan) == "nan"


def test_rows_read_back_exactly():
    rng = np.random.default_rng(1)
    data = rng.standard_normal((500, 41)) * 10.0 ** rng.integers(-300, 300, size=(500, 41))
    lines = loop.csv_lines(data).decode().splitlines()
    back = np.array([[float(v) for v in line.split(",")] for line in lines])
    assert np.array_equal(back, data) and len(lines) == 500


def test_a_value_equal_to_the_one_above_is_copied_right():
    """The writer copies a value with the same bits as the one above it: repeats down a column,
    0.0 above -0.0 and back, NaN, infinities; in one call and split in two (a block's first row
    has none above it)."""
    rng = np.random.default_rng(2)
    data = np.column_stack([np.repeat(rng.standard_normal(50), 4), np.tile([0.0, -0.0, -0.0, 0.0], 50),
                            np.repeat([1.5, math.nan, math.inf, 1e-7, 123456789.123], 40), np.full(200, 167.0),
                            np.arange(200) * 0.01])
    expected = "".join(",".join(map(repr, row)) + "\n" for row in data.tolist())
    assert loop.csv_lines(data).decode() == expected
    assert (loop.csv_lines(data[:77]) + loop.csv_lines(data[77:])).decode() == expected


def _as_doubles(bits) -> np.ndarray:
    return np.asarray(bits, dtype=np.uint64).view(np.float64)


def _aimed(seed) -> np.ndarray:
    """Doubles for each case of the method (about two million)."""
    rng = np.random.default_rng(seed)
    exponents = np.arange(2047, dtype=np.uint64) << np.uint64(52)
    low = np.arange(100, dtype=np.uint64)
    parts = [rng.integers(0, 2 ** 64, size=600_000, dtype=np.uint64),   # any bit pattern
             (exponents[:, None] | low).ravel(),   # every exponent: a power of two and just above
             (exponents[:, None] | (np.uint64(2 ** 52 - 1) - low)).ravel(),   # just below the next
             (exponents[:, None] | rng.integers(0, 2 ** 52, size=(2047, 100), dtype=np.uint64)).ravel(),
             np.arange(1, 200_000, dtype=np.uint64)]   # the smallest subnormals
    near = np.array([10.0 ** k for k in range(-323, 309)] + [5e-324, 2.0 ** -1022, 1.7976931348623157e308])
    steps = np.arange(-40, 41, dtype=np.int64)
    parts.append((near.view(np.int64)[:, None] + steps).ravel().view(np.uint64))   # powers of ten and neighbours
    ints = rng.integers(-2 ** 63, 2 ** 63, size=200_000, dtype=np.int64) >> rng.integers(0, 63, size=200_000)
    parts.append(ints.astype(np.float64).view(np.uint64))
    digits = rng.integers(1, 10 ** 8, size=100_000)   # short decimals of every magnitude, and neighbours
    short = np.array([float(f"{d}e{e}") for d, e in zip(digits.tolist(), rng.integers(-330, 300, 100_000).tolist())])
    parts.append((short.view(np.int64)[:, None] + np.array([-1, 0, 1])).ravel().view(np.uint64))
    # u 10^t exactly halfway between two doubles (u 5^t odd, 54 bits): the doubles either side
    halfway = []
    for t in range(24):
        p5 = 5 ** t
        lo, hi = -(-2 ** 53 // p5), (2 ** 54 - 1) // p5
        for u in rng.integers(lo, hi + 1, size=3000).tolist():
            m = (u | 1) * p5
            if m < 2 ** 54:
                halfway += [math.ldexp((m - 1) // 2, t + 1), math.ldexp((m + 1) // 2, t + 1)]
    parts.append(np.array(halfway).view(np.uint64))
    xs = _as_doubles(np.concatenate(parts))
    xs = np.concatenate([xs, -xs[:1000]])
    return xs[~np.isnan(xs)]


def test_the_same_text_as_repr_in_every_case_of_the_method():
    xs = _aimed(7)
    text = loop.csv_lines(xs.reshape(-1, 1)).decode().split("\n")[:-1]
    wrong = [(repr(x), s) for x, s in zip(xs.tolist(), text) if s != repr(x)]
    assert len(text) == len(xs) > 2_000_000 and not wrong, wrong[:10]


def test_the_table_and_the_logarithms():
    """shortest.c's multiply-and-shift logarithms are the exact floors over their whole
    ranges, and each table entry is floor(10^-k 2^-r) + 1 of 128 bits."""
    def floor_log10(x: Fraction) -> int:
        k = math.floor(math.log10(x.numerator) - math.log10(x.denominator))
        while Fraction(10) ** (k + 1) <= x:
            k += 1
        while Fraction(10) ** k > x:
            k -= 1
        return k

    shift = loop.SHIFT
    for q in range(-1074, 972):   # the binary exponents of the doubles
        assert (q * loop.LOG10_2) >> shift == floor_log10(Fraction(2) ** q), q
        if q > -1074:   # below a power of two the interval is 3/4 as wide
            assert (q * loop.LOG10_2 - loop.LOG10_4_3) >> shift == floor_log10(Fraction(3, 4) * Fraction(2) ** q), q
    assert (-1074 * loop.LOG10_2) >> shift == loop.K_MIN and (971 * loop.LOG10_2) >> shift == loop.K_MAX
    for k in range(loop.K_MIN, loop.K_MAX + 1):
        r = ((-k * loop.LOG2_10) >> shift) - 127
        assert Fraction(2) ** (r + 127) <= Fraction(10) ** -k < Fraction(2) ** (r + 128), k   # floor(log2 10^-k)
        g = loop.shortest_g(k)
        assert 2 ** 127 <= g < 2 ** 128 and g - 1 <= Fraction(10) ** -k / Fraction(2) ** r < g, k
