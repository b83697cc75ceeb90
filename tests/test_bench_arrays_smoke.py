"""Smoke run of ``benchmarks/bench_arrays.py --quick`` (no timing assertions: it runs and prints its table)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_arrays_quick_runs():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_arrays.py"), "--quick"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "strapdown array benchmark: 100,000 samples" in out.stdout
    assert "Padgaonkar formulas" in out.stdout and "max |alpha error|" in out.stdout
