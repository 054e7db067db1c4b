"""The C CSV writer's numbers (:func:`helifmu.cosim.compiled.shortest`, Ryu): the text Python's repr
gives (the shortest that reads back as the same double) for random bit patterns (subnormals,
huge, tiny, NaN, infinities), random values of the ranges a run has, every power of two and
of ten, and the edge cases; and a run's CSV reads back to the same doubles."""
from __future__ import annotations

import math
import random
import struct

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
