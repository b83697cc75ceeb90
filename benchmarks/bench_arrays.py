"""Accelerometer-array reduction speed: ``sd.arrays.solve`` on 1,000,000 samples.

Side by side in one run, repeats interleaved, medians reported:

* ``solve`` nine-accelerometer (3-2-2-2), no gyro — the generic projected gain, one matrix product;
* the textbook Padgaonkar formulas written out in numpy (the reference a lab would code by hand);
* ``solve`` nine-accelerometer with gyro — least squares with known centripetal terms, plus residual;
* ``filters.cfc`` CFC 180 on the nine channels (what a lab does before the reduction).

Target: ≤ 0.1 s for 1M samples of the nine-accelerometer solve.  Input building (the
readings from a closed-form motion) is outside the timed region.

    python benchmarks/bench_arrays.py            # 1,000,000 samples, 7 repeats
    python benchmarks/bench_arrays.py --quick    # 100,000 samples, 3 repeats
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import strapdown as sd


def padgaonkar(y, rx, ry, rz):
    a0x, a0y, a0z, a1y, a1z, a2x, a2z, a3x, a3y = y.T
    return np.stack([
        0.5 * ((a2z - a0z) / ry - (a3y - a0y) / rz),
        0.5 * ((a3x - a0x) / rz - (a1z - a0z) / rx),
        0.5 * ((a1y - a0y) / rx - (a2x - a0x) / ry),
    ], axis=1)  # fmt: skip


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=1_000_000)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--quick", action="store_true")
    args = p.parse_args(argv)
    n, reps = (100_000, 3) if args.quick else (args.samples, args.repeats)
    rho = (0.05, 0.05, 0.05)
    g = sd.arrays.nine_accelerometer(*rho)
    t = np.arange(n) / 10_000.0
    w = np.stack([20 * np.sin(7 * t), 15 * np.cos(5 * t), 10 * np.sin(3 * t + 1)], axis=1)
    al = np.stack([140 * np.cos(7 * t), -75 * np.sin(5 * t), 30 * np.cos(3 * t + 1)], axis=1)
    a = np.stack([200 * np.sin(11 * t), 0 * t, 9.81 + 0 * t], axis=1)
    y = np.ascontiguousarray(g.readings(a, al, w))
    tasks = {
        "solve (nine-accelerometer, no gyro)": lambda: sd.arrays.solve(g, y),
        "Padgaonkar formulas (numpy, hand-written)": lambda: padgaonkar(y, *rho),
        "solve (nine-accelerometer + gyro, least squares + residual)": lambda: sd.arrays.solve(g, y, gyro=w),
        "filters.cfc CFC 180 on the 9 channels": lambda: sd.filters.cfc(y, 10_000.0, 180),
    }
    for f in tasks.values():  # warm-up
        f()
    times = {k: [] for k in tasks}
    for _ in range(reps):
        for k, f in tasks.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    err = np.abs(sd.arrays.solve(g, y).angular_acceleration - al).max() / np.abs(al).max()
    print(f"strapdown array benchmark: {n:,} samples, {reps} interleaved repeats (median)")
    width = max(map(len, tasks))
    base = statistics.median(times["solve (nine-accelerometer, no gyro)"])
    for k, v in times.items():
        m = statistics.median(v)
        print(f"  {k:<{width}}  {m * 1e3:8.1f} ms   {m / base:5.2f}x of solve")
    print(f"  max |alpha error| / peak |alpha| = {err:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
