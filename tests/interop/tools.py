"""The importers nobody here wrote, as shipped: OpenModelica's OMSimulator and the
Reference-FMUs' fmusim (from ``../shared/tools/`` beside the checkout, or where
``HELIFMU_OMSIMULATOR`` / ``HELIFMU_FMUSIM`` point), libcosim (pip ``libcosimpy``). A test
whose tool is absent skips and says which; each tool runs in a process of its own with a
bare environment: nothing preloaded, no PYTHONHOME, the PATH of a plain shell."""
from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
TOOLS = REPO.parent / "shared" / "tools"
#: The environment of a user's shell that has nothing of this project's set.
BARE_ENV = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
#: The Helicopter outputs the tests compare.
STATES = [f"{c}{i}" for c in "qu" for i in range(1, 7)]


def tool(env: str, relative: str) -> Path:
    path = Path(os.environ.get(env) or TOOLS / relative)
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.skip(f"{path} is not there (set {env} to the program, or put ../shared/tools beside the checkout)")
    return path


def run_tool(cmd: list, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """*cmd* in *cwd* with :data:`BARE_ENV`; its output is text (stdout and stderr)."""
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=BARE_ENV, capture_output=True, text=True,
                          timeout=timeout)


def read_csv(path: Path, prefix: str = "") -> dict[str, np.ndarray]:
    """Columns of a CSV result by name (without *prefix*); where a time has several rows
    (OMSimulator writes two per communication point: before and after its exchange), the
    last."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.strip().removeprefix(prefix) for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    time = data[:, 0]
    last = np.append(time[1:] != time[:-1], True)   # the last row of each time
    return {name: data[last, j] for j, name in enumerate(header)}


def reference_experiment() -> dict[str, float]:
    """models/Helicopter_ref.opt (StartTime, StopTime, StepSize, RelTol)."""
    rows = (line.split(",") for line in (REPO / "models" / "Helicopter_ref.opt").read_text().splitlines() if line)
    return {k.strip(): float(v) for k, v in rows}
