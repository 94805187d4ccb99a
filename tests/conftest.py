"""Shared helpers for process-level tests: run scenarios through the real command line."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
RUN_TIMEOUT_S = 600


def mermaid(*args: str, timeout: float = RUN_TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    """Run the mermaid-lite command line in a fresh interpreter."""
    return subprocess.run([sys.executable, "-m", "mermaid_lite.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


def start_mermaid(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "mermaid_lite.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)


def run_ok(*args: str) -> subprocess.CompletedProcess[str]:
    done = mermaid(*args)
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done


def metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def wait_for(condition, timeout: float, what: str, interval: float = 0.05):
    """Poll `condition` until it returns something truthy; fail after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(interval)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def processes_of_run(run_id: str) -> list[psutil.Process]:
    """Every process whose command line names this run id."""
    found = []
    for proc in psutil.process_iter(["cmdline"]):
        try:
            if run_id in " ".join(proc.info["cmdline"] or []):
                found.append(proc)
        except psutil.NoSuchProcess:
            continue
    return found


@pytest.fixture(scope="session")
def table1_run(tmp_path_factory) -> Path:
    """The Table 1 stabilization scenario, run once in lockstep through real processes."""
    out = tmp_path_factory.mktemp("table1")
    run_ok("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"), "--out", str(out),
           "--clock", "lockstep")
    return out
