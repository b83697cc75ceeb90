"""Smoke run of the engine benchmark (``benchmarks/bench_engine.py --quick``).

No timing assertions: it only checks that the benchmark runs to the end with
whichever peers are installed and prints its tables.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks" / "bench_engine.py"


def test_bench_engine_quick_runs():
    out = subprocess.run(
        [sys.executable, str(BENCH), "--quick"],
        capture_output=True, text=True, timeout=300, cwd=ROOT, check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    text = out.stdout
    assert "strapdown engine benchmark" in text
    for header in ("== Speed ==", "== Peak memory", "== Accuracy: attitude error", "== Accuracy: translation error"):
        assert header in text, text[-3000:]
    assert "strapdown magnus4" in text


def test_bench_engine_markdown_quick_runs():
    out = subprocess.run(
        [sys.executable, str(BENCH), "--quick", "--markdown", "--no-memory", "--samples", "20000"],
        capture_output=True, text=True, timeout=300, cwd=ROOT, check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "| task | implementation |" in out.stdout
    assert "| implementation | 100 Hz final (rad) |" in out.stdout


def test_bench_engine_continues_without_peers():
    out = subprocess.run(
        [sys.executable, str(BENCH), "--quick", "--no-memory", "--samples", "20000",
         "--without", "pyins", "--without", "vqf", "--without", "ahrs", "--without", "imufusion"],
        capture_output=True, text=True, timeout=300, cwd=ROOT, check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Peers not available (skipped)" in out.stdout
    assert "== Speed ==" in out.stdout and "strapdown magnus4" in out.stdout
