"""MCAP export/import speed and memory on a long trial (medians of several runs).

    python benchmarks/bench_mcap.py [--samples 1000000] [--repeat 3]

Each export and import runs in a fresh process so its peak RSS is its own.  The
export process also holds the trial and its reconstruction (what ``strapdown
reconstruct IN -o OUT.mcap`` holds), reported separately.  For scale, the
generic dict-based encoder/decoder of mcap-ros2-support is timed on a sample of
messages and extrapolated.  Targets: export ≤ 10 s, import ≤ 5 s,
peak memory ≤ 1.5 GB for 1,000,000 samples.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"export_s": 10.0, "import_s": 5.0, "peak_gb": 1.5}


def rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2  # Linux: KiB


def scenario(samples: int):
    import strapdown as sd

    # 10 s of coning at (samples − 1) / 10 Hz: not a k/rate grid of whole nanoseconds, so the file
    # also carries /strapdown/exact/time (the worst case: 15 messages per sample).
    duration = 10.0
    sc = sd.scenarios.get("coning", rate_hz=(samples - 1) / duration, duration_s=duration)
    return sc, sd.reconstruct(sc.trial, sc.initial)


def child_export(path: str, samples: int) -> dict:
    from strapdown.io.mcap import write_mcap

    sc, rec = scenario(samples)
    before = rss_gb()
    t, c = time.perf_counter(), time.process_time()
    write_mcap(path, sc.trial, rec, truth=sc.truth, progress=False)
    return {"s": time.perf_counter() - t, "cpu": time.process_time() - c, "rss_before_gb": before,
            "peak_gb": rss_gb(), "n": sc.trial.n}


def child_import(path: str) -> dict:
    from strapdown.io.mcap import read_mcap

    t, c = time.perf_counter(), time.process_time()
    got = read_mcap(path, progress=False)
    return {"s": time.perf_counter() - t, "cpu": time.process_time() - c, "peak_gb": rss_gb(), "n": got.trial.n}


def dict_codec_rate(path: str, count: int = 20_000) -> tuple[float, float]:
    """Messages/s of mcap-ros2-support's dict decoder and encoder on the file's first messages."""
    from mcap.reader import make_reader
    from mcap_ros2._dynamic import serialize_dynamic
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = []
        t = time.perf_counter()
        for schema, _, _, m in reader.iter_decoded_messages():
            msgs.append((schema, m))
            if len(msgs) == count:
                break
        dec = len(msgs) / (time.perf_counter() - t)
    encoders = {}
    t = time.perf_counter()
    for schema, m in msgs:
        enc = encoders.get(schema.id)
        if enc is None:
            enc = encoders[schema.id] = serialize_dynamic(schema.name, schema.data.decode())[schema.name]
        enc(_as_dict(m))
    return dec, len(msgs) / (time.perf_counter() - t)


def _as_dict(m):
    if hasattr(m, "__slots__"):
        return {k: _as_dict(getattr(m, k)) for k in m.__slots__}
    if isinstance(m, list):
        return [_as_dict(x) for x in m]
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, path = args.child[0], args.child[1]
        print(json.dumps(child_export(path, args.samples) if kind == "export" else child_import(path)))
        return 0

    with tempfile.TemporaryDirectory() as d:
        path = str(Path(d) / "bench.mcap")
        runs = {"export": [], "import": []}
        for _ in range(args.repeat):
            for kind in ("export", "import"):
                out = subprocess.run([sys.executable, __file__, "--samples", str(args.samples), "--child", kind, path],
                                     capture_output=True, text=True, check=True)
                runs[kind].append(json.loads(out.stdout))
        size = Path(path).stat().st_size
        n = runs["export"][0]["n"]
        with open(path, "rb") as f:
            from mcap.reader import make_reader

            messages = make_reader(f).get_summary().statistics.message_count
        dec_rate, enc_rate = dict_codec_rate(path)

    med = lambda kind, key: statistics.median(r[key] for r in runs[kind])  # noqa: E731
    ex, im = med("export", "s"), med("import", "s")
    ex_peak = max(r["peak_gb"] for r in runs["export"])
    ex_base = statistics.median(r["rss_before_gb"] for r in runs["export"])
    im_peak = max(r["peak_gb"] for r in runs["import"])
    print(f"MCAP benchmark: {n:,} samples, {messages:,} messages ({messages / n:.1f} per sample), "
          f"file {size / 1e6:.0f} MB, median of {args.repeat}")
    print(f"  export  {ex:6.2f} s wall, {med('export', 'cpu'):6.2f} s CPU  ({messages / ex / 1e6:.2f} M msg/s)   "
          f"target ≤ {TARGETS['export_s']:.0f} s  ratio {ex / TARGETS['export_s']:.2f}")
    print(f"  import  {im:6.2f} s wall, {med('import', 'cpu'):6.2f} s CPU  ({messages / im / 1e6:.2f} M msg/s)   "
          f"target ≤ {TARGETS['import_s']:.0f} s  ratio {im / TARGETS['import_s']:.2f}")
    import os

    print(f"  machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end (wall times "
          "suffer when other work runs)")
    print(f"  peak RSS export {ex_peak:.2f} GB (of which trial + reconstruction {ex_base:.2f} GB), "
          f"import {im_peak:.2f} GB   target ≤ {TARGETS['peak_gb']} GB")
    print(f"  mcap-ros2-support dict codec: decode {dec_rate / 1e3:.0f}k msg/s, encode {enc_rate / 1e3:.0f}k msg/s "
          f"→ this file would take ≈ {messages / dec_rate:.0f} s to decode, {messages / enc_rate:.0f} s to encode "
          f"({messages / enc_rate / ex:.0f}× / {messages / dec_rate / im:.0f}× slower)")
    ok = ex <= TARGETS["export_s"] and im <= TARGETS["import_s"] and max(ex_peak, im_peak) <= TARGETS["peak_gb"]
    print("  targets met" if ok else "  TARGETS NOT MET")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
