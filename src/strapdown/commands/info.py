"""``strapdown info FILE``: what a CSV or MCAP file holds.

Channels (topics), message types, counts, rate, duration, gaps and metadata,
as text or ``--json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..io.timing import timing
from ..trial import InputError

__all__ = ["register", "run", "describe", "format_text"]


def describe(path: str | Path, **read_opts: Any) -> dict[str, Any]:
    """A JSON-able description of a ``.mcap`` or ``.csv`` file."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix in (".mme", ".zip") or path.is_dir():
        from ..io.isomme import info_isomme

        return info_isomme(path)
    if suffix == ".mcap":
        from ..io.mcap import info_mcap

        return info_mcap(path, progress=read_opts.get("progress", "auto"))
    if suffix == ".csv":
        from ..io import read

        loaded = read(path, **{k: v for k, v in read_opts.items() if k != "progress"})
        tr = loaded.trial
        channels = {}
        for ch in ("accel", "gyro", "angular_accel", "magnetometer"):
            a = getattr(tr, ch)
            if a is not None:
                channels[ch] = {"type": "(N, 3) float64", "count": int(a.shape[0]),
                                "units": {"accel": "m/s^2", "gyro": "rad/s", "angular_accel": "rad/s^2",
                                          "magnetometer": "uT"}[ch]}
        meta = {k: v for k, v in loaded.meta.items() if not isinstance(v, np.ndarray)}
        return {"path": str(path), "format": "csv", "accel_kind": tr.accel_kind, "channels": channels,
                "timing": timing(tr.time), "metadata": meta}
    raise InputError(f"{path}: unknown file type '{suffix}' (expected .csv or .mcap)")


def _rate_line(tm: dict[str, Any]) -> str:
    if "rate_hz" not in tm:
        return f"{tm.get('samples', 0)} sample(s)"
    s = (f"{tm['rate_hz']:.6g} Hz, {tm['duration_s']:.6g} s, jitter rms {tm['jitter_rms_s']:.3g} s "
         f"(max {tm['jitter_max_s']:.3g} s), {tm['gaps']} gap(s)")
    for g in tm.get("gap_list", [])[:3]:
        s += f"; gap of {g['dt_s']:.6g} s after message {g['after_message']} (t = {g['t_s']:.6g} s)"
    return s


def format_text(d: dict[str, Any]) -> str:
    """The human-readable form of :func:`describe`'s result."""
    if d["format"] == "iso-mme":
        from ..io.isomme import format_info

        return format_info(d)
    lines = [f"{d['path']} ({d['format'].upper()})"]
    if d["format"] == "mcap":
        lines.append(f"profile {d.get('profile')!r}, written by {d.get('library')!r}")
        if d.get("truncated"):
            lines.append(f"TRUNCATED: {d['truncated']}")
        width = max([len(t) for t in d["topics"]] + [5])
        lines.append(f"{'topic':<{width}}  {'type':<34} {'count':>8}  timing")
        for name, t in d["topics"].items():
            timing = _rate_line(t["timing"]) if "timing" in t else t.get("unsupported", "")
            lines.append(f"{name:<{width}}  {t['type']:<34} {t['count']:>8}  {timing}")
    else:
        lines.append(f"accel kind {d['accel_kind']}; {_rate_line(d['timing'])}")
        for name, c in d["channels"].items():
            lines.append(f"  {name:<14} {c['type']}  {c['count']} samples  [{c['units']}]")
    meta = d.get("metadata") or {}
    if meta:
        lines.append("metadata")
        for name, rec in meta.items():
            if isinstance(rec, dict):
                lines.append(f"  {name}")
                for k, v in rec.items():
                    lines.append(f"    {k}: {json.dumps(v, default=str)}")
            else:
                lines.append(f"  {name}: {json.dumps(rec, default=str)}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from .common import read_options

    opts: dict[str, Any] = {"progress": False if args.json else "auto"}
    opts.update({k: v for k, v in read_options(args, args.file).items() if k == "units"})
    d = describe(args.file, **opts)
    print(json.dumps(d, indent=2, default=str) if args.json else format_text(d))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "info",
        help="show the channels, counts, rate, gaps and metadata of a CSV or MCAP file",
        description="Describe a CSV or MCAP file: channels or topics, message types, counts, sample rate, "
        "duration, jitter, gaps and metadata.",
    )
    p.add_argument("file", metavar="FILE", help=".mcap or .csv file, or an ISO-MME test (.mme, its folder, .zip)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--units", default=None, metavar="Q=UNIT[,Q=UNIT]", help="CSV: units of columns without any")
    p.set_defaults(func=run)
