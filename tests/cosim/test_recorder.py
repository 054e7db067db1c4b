"""The writing of a run (:class:`helifmu.cosim.recorder.Recorder`, in a thread of its own while the
next piece steps): the same bytes whatever the size of the pieces and however far behind the
writing falls; Parquet's row groups end where the 2000-step blocks end (as a writer fed one
block at a time makes them, pyarrow's own); an error of the writing is raised, not hung on."""
from __future__ import annotations

import pytest

from helifmu.cosim import compiled
from helifmu.cosim.master import Master
from helifmu.cosim.recorder import Recorder
from helifmu.cosim.sinks import CsvSink, ParquetSink

pytestmark = pytest.mark.skipif(not compiled.available(), reason="the compiled loop cannot be built here")


@pytest.mark.parametrize("piece, queued", [(7, 1), (2000, 4)])
def test_the_same_bytes_and_metrics_whatever_the_pieces(built, tmp_path, monkeypatch, piece, queued):
    ssp = built["native/HelicopterLoop.ssp"]
    ref = Master(ssp).run(60, sink=CsvSink(tmp_path / "ref.csv"))
    monkeypatch.setattr(compiled.CompiledLoop, "PIECE", piece)
    monkeypatch.setattr(Recorder, "QUEUED", queued)   # 1: the writing behind at every piece
    monkeypatch.setattr(Recorder, "STREAMED", 333)
    got = Master(ssp).run(60, sink=CsvSink(tmp_path / "got.csv"))
    assert (tmp_path / "got.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    assert got.steps == ref.steps and got.steps and got.n_steps == ref.n_steps == 6000


@pytest.mark.parametrize("stop, interval, groups", [(150, None, [10001, 5000]), (300, 0.03, [1 + 13 * 666, 1342])])
def test_parquet_row_groups_end_on_the_blocks(built, tmp_path, stop, interval, groups):
    """Row groups as a writer fed one block (2000 steps, or the multiple of the interval
    below it) at a time makes them: the first block end at or past 8192 rows, then the rest."""
    import pyarrow.parquet as pq

    path = tmp_path / "r.parquet"
    Master(built["native/HelicopterLoop.ssp"]).run(stop, sink=ParquetSink(path), output_interval=interval)
    meta = pq.ParquetFile(path).metadata
    assert [meta.row_group(i).num_rows for i in range(meta.num_row_groups)] == groups
    table = pq.read_table(path)
    again = tmp_path / "again.parquet"
    with pq.ParquetWriter(str(again), table.schema, compression="snappy", use_dictionary=False,
                          write_statistics=False) as w:
        start = 0
        for n in groups:
            w.write_table(table.slice(start, n))
            start += n
    assert again.read_bytes() == path.read_bytes()


class _Full(CsvSink):
    """A disk that fills up at the third block."""

    def write_many(self, times, rows):
        self.calls = getattr(self, "calls", 0) + 1
        if self.calls == 3:
            raise OSError(28, "No space left on device")
        super().write_many(times, rows)


class _Shut(CsvSink):
    def open(self, names, n_rows):
        raise PermissionError(13, "Permission denied")


def test_an_error_of_the_writing_is_raised(built, tmp_path):
    sink = _Full(tmp_path / "r.csv")
    with pytest.raises(OSError, match="No space left"):
        Master(built["native/HelicopterLoop.ssp"]).run(60, sink=sink)
    assert sink.f.closed
    with pytest.raises(PermissionError):
        Master(built["native/HelicopterLoop.ssp"]).run(60, sink=_Shut(tmp_path / "s.csv"))


def test_the_figures_copy_takes_more_rows_than_announced(tmp_path):
    import numpy as np

    s = CsvSink(tmp_path / "x.csv")
    s.open(["a.x"], 10)
    for k0 in range(0, 1000, 64):
        ks = np.arange(k0, min(1000, k0 + 64))
        s.write_many(ks * 0.5, ks[:, None] * 2.0)
    time, values = s.close()
    assert np.array_equal(time, np.arange(1000) * 0.5) and np.array_equal(values["a.x"], np.arange(1000) * 2.0)
