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

import _thread
import queue
import threading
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
        from . import compiled

        self.thin_open(names, n_rows)
        self.formatter = compiled.CsvFormatter() if compiled.available() else None
        self.f = open(self.path, "wb")
        self.f.write((",".join(["time", *names]) + "\n").encode())

    def write_many(self, times, rows):
        data = np.column_stack([times, rows])
        if self.formatter is not None:
            self.f.write(self.formatter.format(data))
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
    float64, written as the run goes (snappy), a row group at the end of the first block of
    steps (:func:`helifmu.cosim.stepping.block_steps`) at or past 8192 rows: the rows wait
    column by column in one array, that pyarrow reads without a copy."""

    GROUP_ROWS = 8192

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
        self.columns, self.n_pending = np.empty((len(names) + 1, 0)), 0

    def write_many(self, times, rows, block_end: bool = True):
        """Rows at *times*; *block_end*: they end a block (a row group may end after them)."""
        times = np.asarray(times, float)
        n, p = len(times), self.n_pending
        if p + n > self.columns.shape[1]:   # row groups of a few MB: the memory does not grow
            grown = np.empty((self.columns.shape[0], max(p + n, 2 * self.columns.shape[1], 1024)))
            grown[:, :p] = self.columns[:, :p]
            self.columns = grown
        self.columns[0, p:p + n] = times
        self.columns[1:, p:p + n] = np.asarray(rows, float).reshape(n, -1).T
        self.n_pending = p + n
        self.thin_many(self.columns[:, p:p + n].T)
        if block_end and self.n_pending >= self.GROUP_ROWS:
            self._flush()

    def _flush(self):
        import pyarrow as pa

        if not self.n_pending:
            return
        n, self.n_pending = self.n_pending, 0
        self.writer.write_table(pa.Table.from_arrays([pa.array(c[:n]) for c in self.columns], schema=self.schema))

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
    ``close()``. The rows are written in a thread of their own, while the next ones step
    (the compiled loop and the C writer let go of Python's lock), at most :data:`QUEUED`
    pieces behind; an error of the writing is raised at the next ``steps`` or at ``close``.
    *block*: the steps of a block (where a Parquet file's row group may end)."""

    QUEUED = 4
    STREAMED = 2000

    def __init__(self, sink, names, n_steps: int, start: float, h: float, every: int = 1, block: int = 0):
        self.sink, self.names, self.n_steps, self.start, self.h, self.every = sink, names, n_steps, start, h, every
        self.block = block
        # kept whole in memory, every step: the metrics can come from the rows (step_metrics) when
        # asked for, and the run does not pay for them; otherwise they are streamed
        self.stream = StepStream(names) if not (isinstance(sink, MemorySink) and every == 1) else StepStream([])
        self.done = 0   # steps recorded
        sink.open(names, n_steps // every + 1 + (n_steps % every > 0))
        self.error, self.raised = None, False
        self.pending, self.n_pending = [], 0   # rows not streamed yet
        self.queue: queue.Queue = queue.Queue(self.QUEUED)
        self.working = threading.Lock()   # held by the thread until the last rows are written
        self.working.acquire()
        _thread.start_new_thread(self._work, ())   # not waiting for it to start, as Thread.start does

    def first(self, row):
        self.queue.put((-1, np.array(row, float)[None, :]))

    def steps(self, k0: int, rows):
        """The rows after steps k0 .. k0 + len(rows) - 1."""
        check_interrupt()   # Ctrl-C is noted during the steps, acted on between them
        self._raise()
        if not len(rows):
            return
        self.queue.put((k0, np.array(rows, float)))   # a copy: the engine reuses its array
        self.done = k0 + len(rows)

    def _raise(self):
        if self.error is not None and not self.raised:
            self.raised = True
            raise self.error

    def _work(self):
        try:
            while (item := self.queue.get()) is not None:
                if self.error is None:
                    try:
                        self._write(*item)
                    except BaseException as e:   # noqa: BLE001 -- raised in the run's thread
                        self.error = e
        finally:
            self.working.release()

    def _write(self, k0: int, rows):
        if k0 < 0:   # the row at initialization
            t = np.array([self.start])
            self.sink.write_many(t, rows)
            if self.stream:
                self.stream.add(t, rows)
            return
        ks = np.arange(k0, k0 + len(rows))
        times = self.start + (ks + 1) * self.h
        keep = ((ks + 1) % self.every == 0) | (ks + 1 == self.n_steps)
        more = {"block_end": not self.block or (k0 + len(rows)) % self.block == 0} \
            if isinstance(self.sink, ParquetSink) else {}
        if keep.all():
            self.sink.write_many(times, rows, **more)
        elif keep.any():
            self.sink.write_many(times[keep], rows[keep], **more)
        if self.stream:   # in blocks of STREAMED rows: its cost is per call
            self.pending.append((times, rows))
            self.n_pending += len(rows)
            if self.n_pending >= self.STREAMED:
                self._stream()

    def _stream(self):
        if self.pending:
            self.stream.add(np.concatenate([t for t, _ in self.pending]), np.vstack([r for _, r in self.pending]))
            self.pending, self.n_pending = [], 0

    def close(self):
        """``(time, values)`` of the sink, and the step metrics of every step (None for a run
        kept whole in memory: :func:`helifmu.report.metrics.step_metrics` of its rows gives them)."""
        self.queue.put(None)
        self.working.acquire()
        if self.stream and self.error is None:
            self._stream()
        time, values = self.sink.close()
        self._raise()
        if isinstance(self.sink, MemorySink) and self.every == 1:
            return time, values, None
        return time, values, (self.stream.metrics() if self.stream else [])
