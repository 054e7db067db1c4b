"""helifmu-compare: at the times both results have (no interpolation of a coarse result), or
the finer interpolated onto the coarser (and said), against closed forms; a refusal when
they share too few times; the columns beyond --tolerance named; .mat and Parquet results."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import REPO

COMPARE = str(Path(sys.executable).parent / "helifmu-compare")
REF = REPO / "models" / "Helicopter_ref.csv"


def _run(*args):
    return subprocess.run([COMPARE, *map(str, args)], capture_output=True, text=True, timeout=60)


def _write(path, t, columns, bom=False):
    names = ["time", *columns]
    text = ",".join(names) + "\n" + "".join(",".join(repr(float(x)) for x in row) + "\n"
                                             for row in np.column_stack([t, *columns.values()]))
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


def _largest(out):
    return float(out.split("largest: ")[1].split()[0])


def test_a_coarse_result_is_compared_at_the_times_it_has(tmp_path):
    data = np.genfromtxt(REF, delimiter=",", names=True)
    coarse = _write(tmp_path / "coarse.csv", data["time"][::10], {n: data[n][::10] for n in data.dtype.names[1:]})
    for a, b in ((coarse, REF), (REF, coarse)):   # the same rows: no difference, either way round
        r = _run(a, b, "--tolerance", "0")
        assert r.returncode == 0, r.stdout + r.stderr
        assert _largest(r.stdout) == 0.0 and "at the 51 times both have" in r.stdout


def test_the_finer_is_interpolated_when_the_times_differ_and_it_says_so(tmp_path):
    t_ref, t_res = np.arange(0, 501) * 0.01, np.arange(0, 1352) * 0.0037
    ref = _write(tmp_path / "ref.csv", t_ref, {"x": np.sin(t_ref)})
    res = _write(tmp_path / "res.csv", t_res, {"x": np.sin(t_res)})
    r = _run(res, ref)
    assert r.returncode == 0, r.stderr
    assert "the result (1352 times) interpolated linearly onto the" in r.stdout
    bound = 0.0037 ** 2 / 8   # linear interpolation of sin: h^2/8 max|sin''|
    assert 0 < _largest(r.stdout) <= bound * 1.01
    r = _run(ref, res)   # swapped: the same numbers
    assert "the reference (1352 times) interpolated" in r.stdout and 0 < _largest(r.stdout) <= bound * 1.01


def test_too_few_shared_times_is_a_refusal(tmp_path):
    ref = _write(tmp_path / "ref.csv", np.arange(0, 501) * 0.01, {"x": np.zeros(501)})
    res = _write(tmp_path / "late.csv", np.array([5.0, 6.0, 7.0]), {"x": np.zeros(3)})
    r = _run(res, ref)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "too few to compare" in r.stderr


def test_the_columns_beyond_the_tolerance_are_named(tmp_path):
    t = np.arange(0, 101) * 0.01
    ref = _write(tmp_path / "ref.csv", t, {"a": t, "b": t, "c": t})
    res = _write(tmp_path / "res.csv", t, {"a": t + 1e-9, "b": t + np.where(t > 0.5, 3e-3, 0), "c": t},
                 bom=True)   # a byte order mark, as spreadsheets write
    r = _run(res, ref, "--tolerance", "1e-6")
    assert r.returncode == 1
    assert r.stderr.strip() == "helifmu-compare: beyond --tolerance 1e-06: b (0.003 at 0.51 s)"
    assert _run(res, ref, "--tolerance", "1e-2").returncode == 0


def test_mat_and_parquet_results(built, tmp_path):
    from helifmu.cosim.master import Master
    from helifmu.cosim.sinks import CsvSink, MatSink, ParquetSink

    ssp = built["native/HelicopterLoop.ssp"]
    for sink in (CsvSink(tmp_path / "r.csv"), MatSink(tmp_path / "r.mat"), ParquetSink(tmp_path / "r.parquet")):
        Master(ssp).run(10, sink=sink)
    for other in ("r.mat", "r.parquet"):
        r = _run(tmp_path / other, tmp_path / "r.csv", "--tolerance", "0")
        assert r.returncode == 0 and _largest(r.stdout) == 0.0, r.stdout + r.stderr
        assert "| Helicopter.q1 |" in r.stdout and "at the 1001 times both have" in r.stdout


@pytest.mark.parametrize("content,words", [(b"PK\x03\x04\x92\x00binary", "not a text (CSV) file"),
                                           (b"time,x\n", "a header and at least one row are needed")])
def test_bad_files_are_one_line(tmp_path, content, words):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(content)
    r = _run(bad, REF)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and words in r.stderr, r.stderr
    assert str(bad) in r.stderr
