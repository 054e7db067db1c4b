"""The results of helifmu-loop from every step: the step metrics are those of every step of the
run (the batch :func:`helifmu.report.metrics.step_metrics` over a run kept whole in memory, and the
scenario's own step times), whatever the output interval and the figure's thinning; the
.mat and Parquet files hold what the in-memory run holds (read back by scipy and pyarrow)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helifmu.cosim import compiled, sinks, stepstream
from helifmu.cosim.master import Master
from helifmu.report.metrics import step_metrics
from helifmu.cosim.sinks import CsvSink, MatSink, ParquetSink
from helifmu.cosim.stepstream import StepStream

LOOP = str(Path(sys.executable).parent / "helifmu-loop")


def _synthetic(rng, n=3000, h=0.01):
    """References that step at random times and lagged, noisy responses (yaw wrapped, and
    turning more than once in some steps)."""
    t = np.arange(n + 1) * h
    values = {}
    for ref, state, yaw in (("q1_ref", "q1", False), ("q3_ref", "q3", False), ("q6_ref", "q6", True)):
        r = np.zeros(n + 1)
        for k in sorted(rng.choice(np.arange(1, n), size=6, replace=False)):
            r[k:] = rng.uniform(-4, 4) if yaw else rng.uniform(-2, 2)
        y = np.zeros(n + 1)
        for k in range(1, n + 1):
            y[k] = y[k - 1] + 0.03 * (r[k] - y[k - 1]) + 0.004 * rng.standard_normal()
        values[f"References.{ref}"] = r
        values[f"Helicopter.{state}"] = (y + math.pi) % (2 * math.pi) - math.pi if yaw else y
    return t, values


@pytest.mark.parametrize("seed", range(6))
def test_streamed_metrics_equal_the_batch_ones_in_any_chunks(seed):
    rng = np.random.default_rng(seed)
    t, values = _synthetic(rng)
    names = list(values)
    rows = np.column_stack([values[n] for n in names])
    stream = StepStream(names)
    i = 0
    while i < len(t):   # chunks of 1 to 700 rows, cut anywhere (a change at a chunk's first row too)
        j = min(len(t), i + int(rng.integers(1, 700)))
        stream.add(t[i:j], rows[i:j])
        i = j
    got, want = stream.metrics(), step_metrics(t, values)
    assert len(got) == len(want) == 18
    for a, b in zip(got, want):
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(b[k], float):
                assert a[k] == pytest.approx(b[k], rel=1e-12, abs=1e-12), (k, a, b)
            else:
                assert a[k] == b[k], (k, a, b)


def _streamed(t, values, chunks, use_c, monkeypatch):
    monkeypatch.setattr(stepstream, "USE_C", use_c)
    names = list(values)
    rows = np.column_stack([values[n] for n in names])
    stream = StepStream(names)
    assert (stream.kernel is not None) == use_c
    for i, j in zip(chunks[:-1], chunks[1:]):
        stream.add(t[i:j], rows[i:j])
    return stream.metrics()


@pytest.mark.skipif(not compiled.available(), reason="the compiled loop cannot be built here")
@pytest.mark.parametrize("seed", range(8))
def test_the_c_window_gives_numpys_numbers_bit_for_bit(seed, monkeypatch, built):
    """Synthetic steps (the yaw wrapped, some turning more than four times, a NaN in a
    response, a target met exactly) and the native loop's 60 s, in random chunks: the same
    text of every number through the C version of a window's samples and through numpy."""
    rng = np.random.default_rng(seed)
    if seed < 7:
        t, values = _synthetic(rng)
        values["Helicopter.q6"] = (values["Helicopter.q6"] + (0.02 * seed) * np.arange(len(t))  # drifting turns
                                   + math.pi) % (2 * math.pi) - math.pi
        if seed % 2:
            values["Helicopter.q1"][rng.integers(100, len(t))] = math.nan
        values["Helicopter.q3"][-50:] = values["References.q3_ref"][-1]   # exactly on the target
    else:
        run = Master(built["native/HelicopterLoop.ssp"]).run(60.0)
        t, values = run.time, run.values
    cuts = np.unique(np.concatenate([[0, len(t)], rng.integers(1, len(t), size=12)]))
    want = _streamed(t, values, cuts, False, monkeypatch)
    assert repr(_streamed(t, values, cuts, True, monkeypatch)) == repr(want) and len(want) >= 8


def test_loop_metrics_come_from_every_step_whatever_the_interval(built, tmp_path, monkeypatch):
    ssp = built["native/HelicopterLoop.ssp"]
    whole = Master(ssp).run(120)   # every step, in memory: the batch metrics of it
    want = step_metrics(whole.time, whole.values)
    assert [m["time"] for m in want] == [5, 15, 25, 35, 45, 45, 45, 45]   # the scenario's steps
    monkeypatch.setattr(sinks, "PLOT_POINTS", 500)   # a figure's copy much thinner than the run
    for interval in (None, 0.5):
        r = Master(ssp).run(120, sink=CsvSink(tmp_path / "r.csv"), output_interval=interval)
        assert len(r.time) < 800 and r.n_steps == 12000
        assert r.steps == want
    out = subprocess.run([LOOP, str(ssp), "--stop-time", "120", "--output-interval", "0.5", "--no-progress",
                          "--no-plot", "-o", str(tmp_path / "cli.csv")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "cli.steps.json").read_text()) == want
    assert "12000 steps of 0.01 s" in out.stdout


def test_mat_and_parquet_hold_the_run(built, tmp_path):
    from scipy.io import loadmat
    import pyarrow.parquet as pq

    ssp = built["native/HelicopterLoop.ssp"]
    whole = Master(ssp).run(30)
    Master(ssp).run(30, sink=MatSink(tmp_path / "r.mat"))
    Master(ssp).run(30, sink=ParquetSink(tmp_path / "r.parquet"), output_interval=0.02)
    mat = loadmat(str(tmp_path / "r.mat"))
    assert np.array_equal(mat["time"].ravel(), whole.time)
    table = pq.read_table(tmp_path / "r.parquet")
    assert np.array_equal(table.column("time").to_numpy(), whole.time[::2])
    for name, v in whole.values.items():
        comp, var = name.split(".")
        assert np.array_equal(mat[comp][var][0, 0].ravel(), v), name
        assert np.array_equal(table.column(name).to_numpy(), v[::2]), name
    assert not list(tmp_path.glob("*.tmp"))   # the .mat's scratch file is gone


def test_csv_values_read_back_exactly(built, tmp_path):
    ssp = built["native/HelicopterLoop.ssp"]
    whole = Master(ssp).run(5)
    Master(ssp).run(5, sink=CsvSink(tmp_path / "r.csv"))
    data = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True, deletechars="")
    assert np.array_equal(data["time"], whole.time)
    for name, v in whole.values.items():
        assert np.array_equal(data[name], v), name


def test_the_figures_copy_keeps_the_last_row_and_no_block_of_the_run(tmp_path, monkeypatch):
    monkeypatch.setattr(sinks, "PLOT_POINTS", 100)
    s = CsvSink(tmp_path / "x.csv")
    s.open(["a.x"], 1001)
    for k0 in range(0, 1001, 77):
        ks = np.arange(k0, min(1001, k0 + 77))
        s.write_many(ks * 0.1, ks[:, None] * 1.0)
    time, values = s.close()
    assert len(time) <= 102 and time[-1] == pytest.approx(100.0)
    assert all(b.base is None for b in s.kept)   # copies: the blocks written are not kept alive
