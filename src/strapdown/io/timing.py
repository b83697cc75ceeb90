"""Rate, jitter and gaps of a time base: what `strapdown info` and the MCAP reader report."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["timing"]


def timing(t: np.ndarray, per_second: float = 1.0) -> dict[str, Any]:
    """Describe a time base: median rate, jitter, and gaps (steps > 1.5 × the median).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Instants in any unit: float seconds, or int64 nanoseconds with
        ``per_second=1e9`` (differences are taken before converting, so large
        absolute stamps lose nothing).
    per_second : float
        Units of ``t`` per second.

    Returns
    -------
    dict
        ``samples``, ``duration_s``, ``rate_hz``, ``median_dt_s``, ``jitter_rms_s``,
        ``jitter_max_s``, ``gaps`` and the first ten in ``gap_list``.
    """
    if t.shape[0] < 2:
        return {"samples": int(t.shape[0])}
    dt = np.diff(t).astype(np.float64) / per_second
    med = float(np.median(dt))
    gaps = np.flatnonzero(dt > 1.5 * med)
    return {
        "samples": int(t.shape[0]), "duration_s": float((t[-1] - t[0]) / per_second),
        "rate_hz": 1.0 / med if med > 0 else float("inf"), "median_dt_s": med,
        "jitter_rms_s": float(np.sqrt(np.mean((dt - med) ** 2))), "jitter_max_s": float(np.max(np.abs(dt - med))),
        "gaps": int(gaps.shape[0]),
        "gap_list": [{"after_message": int(k), "t_s": float((t[k] - t[0]) / per_second), "dt_s": float(dt[k])}
                     for k in gaps[:10]],
    }
