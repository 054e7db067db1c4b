"""A campaign's results on disk: rows written as the runs finish, kept when the campaign is
interrupted, skipped by ``--resume``, and at the end one table sorted by run, its summary
and its figure.

While the campaign runs, each finished chunk is a Parquet file (and the envelope of its
runs an ``.npz``) in ``OUTPUT.parts/``, written under a temporary name and renamed, so that a
killed campaign leaves only whole parts. :meth:`Journal.finish` merges the parts (and the
rows of an OUTPUT being resumed) into OUTPUT, Parquet or CSV by its suffix, sorted by
``sample`` and ``reference``, and removes the parts.
"""
from __future__ import annotations

import csv
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..cli import UserError

SUFFIXES = (".parquet", ".csv")
#: The summary's metrics, in order, with their units (and a factor to show them in).
SUMMARY = (("rise.max", "s", 1.0), ("settling.max", "s", 1.0), ("unsettled", "", 1.0),
           ("overshoot.max", "cm", 100.0), ("overshoot_yaw.max", "deg", math.degrees(1.0)),
           ("error_after_settling.max", "cm", 100.0), ("yaw_error_after_settling.max", "deg", math.degrees(1.0)),
           ("tilt.max", "deg", math.degrees(1.0)), ("saturation.f_MR3", "s", 1.0), ("saturation.t_MR1", "s", 1.0),
           ("saturation.t_MR2", "s", 1.0), ("saturation.t_MR3", "s", 1.0), ("saturation.f_TR2", "s", 1.0),
           ("wall_time", "ms", 1e3))
QUANTILES = (0.0, 0.05, 0.5, 0.95, 1.0)


def read_rows(path: Path) -> list[dict]:
    """The rows of a results file (Parquet or CSV)."""
    if path.suffix == ".parquet":
        return pq.read_table(path).to_pylist()
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for k, v in row.items():
            if k in ("status", "message", "reference"):
                continue
            try:
                row[k] = float(v) if v != "" else math.nan
            except ValueError:
                pass
        row["sample"] = int(row["sample"])
    return rows


def _table(rows: list[dict]) -> pa.Table:
    """Rows as a table: ``sample`` an integer, text columns strings, the rest float64."""
    columns = list(dict.fromkeys(k for row in rows for k in row))
    text = {"status", "message", "reference"}
    arrays = []
    for name in columns:
        values = [row.get(name) for row in rows]
        if name == "sample":
            arrays.append(pa.array(values, pa.int64()))
        elif name in text:
            arrays.append(pa.array([None if v is None else str(v) for v in values], pa.string()))
        else:
            arrays.append(pa.array([math.nan if v is None else float(v) for v in values], pa.float64()))
    return pa.Table.from_arrays(arrays, names=columns)


class Journal:
    """The rows of the campaign so far: *output* and its ``.parts/`` folder."""

    def __init__(self, output: Path, resume: bool):
        self.output = Path(output)
        if self.output.suffix not in SUFFIXES:
            raise UserError(f"--output {self.output}: the suffix chooses the format, .parquet or .csv")
        self.parts = self.output.with_name(self.output.name + ".parts")
        self.previous: list[dict] = []
        if resume:
            if self.output.exists():
                self.previous = read_rows(self.output)
        else:   # a new campaign: what an earlier one left goes
            shutil.rmtree(self.parts, ignore_errors=True)
            self.envelope_file().unlink(missing_ok=True)
        self.parts.mkdir(parents=True, exist_ok=True)
        self.n_parts = len(list(self.parts.glob("part-*.parquet")))

    def done(self) -> set[tuple[int, str]]:
        """(sample, reference) of every run already written (resumed or in the parts)."""
        keys = {(int(r["sample"]), r.get("reference") or "") for r in self.previous}
        for part in sorted(self.parts.glob("part-*.parquet")):
            columns = [c for c in ("sample", "reference") if c in pq.read_schema(part).names]
            t = pq.read_table(part, columns=columns).to_pylist()
            keys |= {(int(r["sample"]), r.get("reference") or "") for r in t}
        return keys

    def write(self, rows: list[dict], envelopes: dict):
        """A finished chunk: its rows and the envelope of its runs, by reference name."""
        self.n_parts += 1
        stem = self.parts / f"part-{os.getpid()}-{self.n_parts:06d}"
        tmp = stem.with_suffix(".tmp")
        pq.write_table(_table(rows), tmp)
        if envelopes:
            with open(tmp.with_suffix(".npztmp"), "wb") as f:
                np.savez(f, **{f"{name}|{k}": a for name, (lo, hi, n) in envelopes.items()
                               for k, a in (("min", lo), ("max", hi), ("n", np.array(n)))})
            os.replace(tmp.with_suffix(".npztmp"), stem.with_suffix(".npz"))
        os.replace(tmp, stem.with_suffix(".parquet"))

    def envelope_file(self) -> Path:
        return self.output.with_suffix(".envelope.npz")

    def merged_envelopes(self) -> dict:
        """The envelope over all parts and the resumed output, by reference name."""
        env: dict = {}
        for path in [self.envelope_file(), *sorted(self.parts.glob("part-*.npz"))]:
            if not path.exists():
                continue
            with np.load(path) as z:
                names = {k.rsplit("|", 1)[0] for k in z.files}
                for name in names:
                    lo, hi, n = z[f"{name}|min"], z[f"{name}|max"], int(z[f"{name}|n"])
                    if name in env:
                        a, b, m = env[name]
                        env[name] = (np.minimum(a, lo), np.maximum(b, hi), m + n)
                    else:
                        env[name] = (lo, hi, n)
        return env

    def finish(self) -> tuple[list[dict], dict]:
        """Merge everything into OUTPUT, sorted by run; remove the parts; the rows and the
        envelopes by reference name."""
        rows = list(self.previous)
        for part in sorted(self.parts.glob("part-*.parquet")):
            rows += pq.read_table(part).to_pylist()
        rows.sort(key=lambda r: (int(r["sample"]), r.get("reference") or ""))
        env = self.merged_envelopes()
        self.output.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.output.with_name(self.output.name + ".tmp")
        if self.output.suffix == ".parquet":
            pq.write_table(_table(rows), tmp)
        else:
            columns = list(dict.fromkeys(k for row in rows for k in row))
            with open(tmp, "w", newline="") as f:
                w = csv.DictWriter(f, columns)
                w.writeheader()
                for row in rows:
                    w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else
                                    repr(v) if isinstance(v, float) else v) for k, v in row.items()})
        os.replace(tmp, self.output)
        if env:
            np.savez(self.envelope_file(), **{f"{name}|{k}": a for name, (lo, hi, n) in env.items()
                                                for k, a in (("min", lo), ("max", hi), ("n", np.array(n)))})
        shutil.rmtree(self.parts, ignore_errors=True)
        return rows, env


def summary(rows: list[dict]) -> str:
    """Markdown: the quantiles of each metric over the runs that finished, the runs by
    status, and the failed runs."""
    ok = [r for r in rows if r.get("status") == "ok"]
    lines = [f"{len(rows)} runs: " + ", ".join(f"{s} {sum(r.get('status') == s for r in rows)}"
                                                for s in dict.fromkeys(r.get("status") for r in rows)), ""]
    lines += ["| metric | unit | min | 5% | median | 95% | max |", "|---|---|---:|---:|---:|---:|---:|"]
    for name, unit, k in SUMMARY:
        x = np.array([r.get(name, math.nan) for r in ok], dtype=float)
        x = x[np.isfinite(x)]
        if not len(x):
            continue
        q = np.quantile(x * k, QUANTILES)
        lines.append(f"| {name} | {unit} | " + " | ".join(f"{v:.4g}" for v in q) + " |")
    failed = [r for r in rows if r.get("status") != "ok"]
    if failed:
        lines += ["", "Failed runs:", "", "| sample | reference | status | message |", "|---:|---|---|---|"]
        for r in failed[:50]:
            lines.append(f"| {r['sample']} | {r.get('reference') or ''} | {r['status']} | "
                         f"{str(r.get('message', '')).replace('|', '/')[:200]} |")
        if len(failed) > 50:
            lines.append(f"| ... | | | {len(failed) - 50} more in the results |")
    return "\n".join(lines)


def figure(rows: list[dict], varied: list[str], envelopes: dict, grid_time: np.ndarray, path: Path,
           title: str) -> Path:
    """Histograms of the metrics, each metric against each varied variable, and the
    envelope of q1, q2, q3 and q6 over the runs (the envelopes' first four rows) with their
    references (the next four), by reference name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .worker import ENVELOPE

    ok = [r for r in rows if r.get("status") == "ok"]

    def column(name):
        return np.array([float(r.get(name, math.nan)) for r in ok])

    # the metrics that vary over the runs (a constant one is said in its panel's place)
    metrics = [(n, u, k) for n, u, k in SUMMARY if n != "wall_time" and np.isfinite(column(n)).any()]
    varying = [(n, u, k) for n, u, k in metrics if np.ptp(column(n)[np.isfinite(column(n))]) > 0]
    scatter = varying if varied else []
    groups = sorted({r.get("reference") or "" for r in ok})   # a colour per references file

    def label(name):
        return Path(name).name if name else "References"
    varied = varied[:6]
    n_cols = max(4, len(varied))
    hist_rows = -(-len(varying) // n_cols)
    n_rows = 1 + hist_rows + len(scatter)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(3.6 * n_cols, 2.4 * n_rows), squeeze=False)
    for ax in axes.ravel():
        ax.set_visible(False)
    for j, state in enumerate(ENVELOPE):   # first row: the envelopes
        ax = axes[0][j]
        ax.set_visible(True)
        angle = state == "q6"
        k = math.degrees(1.0) if angle else 1.0
        for n, (name, (lo, hi, count)) in enumerate(sorted(envelopes.items())):
            ax.fill_between(grid_time, lo[j] * k, hi[j] * k, alpha=0.35, color=f"C{n}",
                            label=f"{Path(name).name if name else 'References'}: {count} runs")
            if len(lo) > len(ENVELOPE) + j:
                ax.plot(grid_time, lo[len(ENVELOPE) + j] * k, "--", color=f"C{n}", lw=1)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{state} [{'deg' if angle else 'm'}] (reference dashed)")
        ax.legend(fontsize=7)
    which = np.array([r.get("reference") or "" for r in ok])
    for i, (name, unit, k) in enumerate(varying):
        ax = axes[1 + i // n_cols][i % n_cols]
        x = column(name) * k
        ax.set_visible(True)
        bins = np.histogram_bin_edges(x[np.isfinite(x)], bins=30)
        for n, g in enumerate(groups):
            y = x[(which == g) & np.isfinite(x)]
            ax.hist(y, bins=bins, color=f"C{n}", alpha=0.6 if len(groups) > 1 else 1.0, label=label(g))
        ax.set_xlabel(f"{name} [{unit}]" if unit else name)
        ax.set_ylabel("runs")
    for i, (name, unit, k) in enumerate(scatter):
        for j, var in enumerate(varied):
            ax = axes[1 + hist_rows + i][j]
            ax.set_visible(True)
            for n, g in enumerate(groups):
                pick = which == g
                ax.plot(column(var)[pick], column(name)[pick] * k, ".", ms=3, color=f"C{n}", label=label(g))
            ax.set_xlabel(var)
            ax.set_ylabel(f"{name} [{unit}]" if unit else name)
    constant = [n for n, _, _ in metrics if n not in {m[0] for m in varying}]
    if constant:
        title += "\nthe same in every run: " + ", ".join(f"{n} = {column(n)[np.isfinite(column(n))][0]:g}"
                                                      for n in constant)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=70)
    plt.close(fig)
    return Path(path)
