"""Where the master's results go as the run goes: :class:`MemorySink` (kept, returned),
:class:`CsvSink`, :class:`MatSink` and :class:`ParquetSink` (streamed to a file, with a
thinned copy of at most :data:`PLOT_POINTS` rows for the figure); and :class:`Recorder`,
which the master feeds every step: it passes the rows of the output interval on to the sink
and every row to the step metrics (:class:`helifmu.cosim.stepstream.StepStream`), so that these
come from every step whatever the output interval and the figure's thinning.

A sink has ``open(names, n_rows)``, ``write_many(times, rows)`` and ``close()``, which
returns ``(time, {name: values})``: all rows (memory) or the thinned copy (files).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cli import check_interrupt
from .stepstream import StepStream

#: The most rows a file sink keeps in memory for the figure.
PLOT_POINTS = 20000


class MemorySink:
    """Keeps every row written: the Result of :meth:`helifmu.cosim.master.Master.run` without a file."""

    def open(self, names, n_rows):
        self.names, self.blocks = names, []

    def write_many(self, times, rows):
        self.blocks.append(np.column_stack([times, rows]))

    def write(self, t, row):
        self.write_many([t], [row])

    def close(self):
        data = np.vstack(self.blocks) if self.blocks else np.zeros((0, len(self.names) + 1))
        return data[:, 0], {n: data[:, i + 1] for i, n in enumerate(self.names)}


class Thinned:
    """A file sink's copy of at most PLOT_POINTS rows (every k-th, the last one too), for the
    figure: copies of the rows, so that no block of the run stays referenced."""

    def thin_open(self, names, n_rows):
        self.names, self.k, self.i, self.kept, self.last = names, max(1, -(-n_rows // PLOT_POINTS)), 0, [], None

    def thin_many(self, data):
        first = (-self.i) % self.k   # the first of these rows that is a k-th
        self.kept.append(np.array(data[first::self.k]))
        self.i += len(data)
        self.last = (self.i - 1, np.array(data[-1])) if len(data) else self.last

    def write(self, t, row):
        self.write_many(np.array([t]), np.asarray(row, float)[None, :])

    def thin_close(self):
        data = np.vstack(self.kept) if self.kept else np.zeros((0, len(self.names) + 1))
        if self.last is not None and (self.last[0] % self.k):   # the end of the run is in the figure
            data = np.vstack([data, self.last[1][None, :]])
        return data[:, 0], {n: data[:, i + 1] for i, n in enumerate(self.names)}


def _parent_exists(path: Path):
    from ..errors import UserError

    if not path.parent.is_dir():
        raise UserError(f"--output {path}: no folder {path.parent} (create it first)")


class CsvSink(Thinned):
    """Rows written to *path* as they come: a plain header ``time,Component.variable,...``,
    then one line per recorded time, each value in the shortest form that reads back as the
    same double (as Python's repr), formatted in C where it can be."""

    def __init__(self, path):
        self.path = Path(path)

    def open(self, names, n_rows):
        self.thin_open(names, n_rows)
        self.f = open(self.path, "wb")
        self.f.write((",".join(["time", *names]) + "\n").encode())

    def write_many(self, times, rows):
        from . import compiled

        data = np.column_stack([times, rows])
        if compiled.available():
            self.f.write(compiled.csv_lines(data))
        else:
            self.f.write("".join(",".join(map(repr, r)) + "\n" for r in data.tolist()).encode())
        self.thin_many(data)

    def close(self):
        self.f.close()
        return self.thin_close()


class MatSink(Thinned):
    """A MATLAB file (v5): ``time`` and one struct per component, ``Helicopter.q1`` as in the
    SSP. Rows go to a scratch file beside it as they come, in blocks stored column by column,
    then each column is copied block by block into the .mat (:mod:`helifmu.cosim.matfile`): the
    memory does not grow with the run."""

    def __init__(self, path):
        self.path = Path(path)

    def open(self, names, n_rows):
        self.thin_open(names, n_rows)
        self.raw_path = self.path.with_name(self.path.name + ".rows.tmp")
        self.f = open(self.raw_path, "wb")
        self.blocks: list[tuple[int, int]] = []   # (offset, rows) of each block
        self.offset = 0

    def write_many(self, times, rows):
        data = np.column_stack([times, rows]).astype("<f8")
        block = np.asfortranarray(data)
        self.f.write(block.T.tobytes())   # column-major: column j of the block is contiguous
        self.blocks.append((self.offset, len(data)))
        self.offset += data.nbytes
        self.thin_many(data)

    def close(self):
        from .matfile import write_columns

        self.f.close()
        n_cols = len(self.names) + 1
        try:
            with open(self.raw_path, "rb") as raw:
                def column(j):
                    for offset, n in self.blocks:
                        raw.seek(offset + j * n * 8)
                        yield np.frombuffer(raw.read(n * 8), dtype="<f8")

                n_rows = sum(n for _, n in self.blocks)
                write_columns(self.path, ["time", *self.names], n_rows, column, n_cols)
        finally:
            self.raw_path.unlink(missing_ok=True)
        return self.thin_close()


class ParquetSink(Thinned):
    """A Parquet file (pyarrow): a column ``time`` and one per output ``Component.variable``,
    float64, written a row group per 8192 rows as the run goes (snappy)."""

    def __init__(self, path):
        self.path = Path(path)

    def open(self, names, n_rows):
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.thin_open(names, n_rows)
        self.schema = pa.schema([(n, pa.float64()) for n in ["time", *names]])
        # no dictionary encoding nor statistics: simulated doubles hardly repeat, and they cost
        # two thirds of the writing time
        self.writer = pq.ParquetWriter(str(self.path), self.schema, compression="snappy", use_dictionary=False,
                                       write_statistics=False)
        self.pending, self.n_pending = [], 0

    def write_many(self, times, rows):
        data = np.column_stack([times, rows])
        self.pending.append(data)
        self.n_pending += len(data)
        if self.n_pending >= 8192:   # row groups of a few MB: the memory does not grow
            self._flush()
        self.thin_many(data)

    def _flush(self):
        import pyarrow as pa

        if not self.pending:
            return
        data = np.vstack(self.pending)
        self.pending, self.n_pending = [], 0
        self.writer.write_table(pa.Table.from_arrays([pa.array(np.ascontiguousarray(data[:, j]))
                                                      for j in range(data.shape[1])], schema=self.schema))

    def close(self):
        self._flush()
        self.writer.close()
        return self.thin_close()


SINKS = {".csv": CsvSink, ".mat": MatSink, ".parquet": ParquetSink}


def sink_for(path: Path):
    """The file sink of *path* by its suffix; its folder must exist (no folder is made)."""
    from ..errors import UserError

    path = Path(path)
    if path.suffix.lower() not in SINKS:
        raise UserError(f"--output {path}: the suffix chooses the format, one of {', '.join(SINKS)}")
    if path.is_dir():
        raise UserError(f"--output {path}: a folder; give a file name such as {path / 'results.csv'}")
    _parent_exists(path)
    return SINKS[path.suffix.lower()](path)


class Recorder:
    """What the master writes every step into: the rows of every *every*-th step (and the
    last) to *sink*, every row to the step metrics. ``first(t, row)`` at initialization,
    then ``steps(k0, rows)`` for the rows after steps k0, k0 + 1, ... (in order),
    ``close()``."""

    def __init__(self, sink, names, n_steps: int, start: float, h: float, every: int = 1):
        self.sink, self.names, self.n_steps, self.start, self.h, self.every = sink, names, n_steps, start, h, every
        # kept whole in memory, every step: the metrics can come from the rows (step_metrics) when
        # asked for, and the run does not pay for them; otherwise they are streamed
        self.stream = StepStream(names) if not (isinstance(sink, MemorySink) and every == 1) else StepStream([])
        self.done = 0   # steps recorded
        sink.open(names, n_steps // every + 1 + (n_steps % every > 0))

    def first(self, row):
        row = np.asarray(row, float)[None, :]
        t = np.array([self.start])
        self.sink.write_many(t, row)
        if self.stream:
            self.stream.add(t, row)

    def steps(self, k0: int, rows):
        """The rows after steps k0 .. k0 + len(rows) - 1."""
        check_interrupt()   # Ctrl-C is noted during the steps, acted on between them
        rows = np.asarray(rows, float)
        if not len(rows):
            return
        ks = np.arange(k0, k0 + len(rows))
        times = self.start + (ks + 1) * self.h
        keep = ((ks + 1) % self.every == 0) | (ks + 1 == self.n_steps)
        if keep.all():
            self.sink.write_many(times, rows)
        elif keep.any():
            self.sink.write_many(times[keep], rows[keep])
        if self.stream:
            self.stream.add(times, rows)
        self.done = int(ks[-1]) + 1

    def close(self):
        """``(time, values)`` of the sink, and the step metrics of every step (None for a run
        kept whole in memory: :func:`helifmu.report.metrics.step_metrics` of its rows gives them)."""
        time, values = self.sink.close()
        if isinstance(self.sink, MemorySink) and self.every == 1:
            return time, values, None
        return time, values, (self.stream.metrics() if self.stream else [])
