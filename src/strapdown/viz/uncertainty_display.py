"""How big to draw the 1σ uncertainty ellipsoids: a display exaggeration, and labels with the true sizes.

A ZUPT-aided walk of 28 m keeps its position to millimetres: drawn to scale, the 1σ
ellipsoid would be a speck under the body.  Both viewers therefore draw it scaled by
one factor per reconstruction (a 1-2-5 step, never below 1), chosen so that the
largest ellipsoid of the trajectory has its middle axis up to :data:`FILL` times the drawn
body (a few % of the view, like the body; the uncertainty grows along a walk, so earlier
ones are smaller).  The middle axis, not the longest: a foot's ellipsoid is a flat disc
(height is well known), and sized by its longest axis it would be a needle; the longest
axis is still kept within :data:`CAP` bodies so a needle does not cross the scene.  Say so in
the label ("1σ ×50"), next to the true half-sizes.  The plots (bands, σ per axis) stay
at true size.  Viewer-free: no rerun or viser import here.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["exaggeration", "sigma_label", "FILL", "CAP"]

#: Largest drawn middle half-size of the enlarged ellipsoids, in drawn body sizes.
FILL = 2.0
#: Largest drawn longest half-size, in drawn body sizes.
CAP = 8.0


def exaggeration(half_sizes: np.ndarray, body_m: float, fill: float = FILL, cap: float = CAP) -> float:
    """Display factor of the 1σ ellipsoids: the largest 1-2-5 step ``f ≥ 1`` with ``f·r_mid ≤ fill·body_m``
    and ``f·r_max ≤ cap·body_m``.

    Parameters
    ----------
    half_sizes : (M, 3) m
        True half-sizes of the ellipsoids along the trajectory; ``r_mid`` is the largest
        middle half-size (the median of each row's three, maximised over the rows), ``r_max``
        the largest half-size.
    body_m : float, m
        Drawn size of the body (the scene's scale for small things).
    fill, cap : float
        Largest drawn middle and longest half-size, in drawn body sizes.

    Returns
    -------
    float
        ``f = max(1, step_down(min(fill·body_m / r_mid, cap·body_m / r_max)))`` with ``step_down`` the largest
        value of {1, 2, 5}·10^k not above its argument; 1 when ``r_mid`` is 0 or not finite.

    Examples
    --------
    >>> exaggeration(np.array([[0.001, 0.004, 0.002]]), body_m=0.075)   # 2·0.075/0.002 = 75 → 50
    50.0
    >>> exaggeration(np.array([[2.0, 1.0, 1.0]]), body_m=0.3)           # already larger: to scale
    1.0
    """
    h = np.asarray(half_sizes, dtype=float).reshape(-1, 3)
    r = float(np.nanmax(np.median(h, axis=1))) if h.size else 0.0
    if not (math.isfinite(r) and r > 0.0 and body_m > 0.0):
        return 1.0
    x = min(fill * float(body_m) / r, cap * float(body_m) / float(np.nanmax(h)))
    if x <= 1.0:
        return 1.0
    e = math.floor(math.log10(x))
    best = 1.0
    for k in (e - 1, e):
        for m in (1.0, 2.0, 5.0):
            v = m * 10.0**k
            if v <= x * (1 + 1e-12):
                best = max(best, v)
    return best


def _length(x: float) -> str:
    return f"{x / 1000:.3g} km" if x >= 1000 else f"{x:.3g} m" if x >= 1 else f"{x * 1000:.3g} mm"


def sigma_label(half_sizes: np.ndarray, factor: float = 1.0) -> str:
    """Label of a 1σ ellipsoid: the display factor (when > 1) and the three true half-sizes.

    Examples
    --------
    >>> sigma_label(np.array([0.000555262, 0.0123, 2.5]))
    '1σ: 0.555 mm × 12.3 mm × 2.5 m'
    >>> sigma_label(np.array([0.001, 0.002, 0.004]), 50.0)
    '1σ ×50 (drawn enlarged): 1 mm × 2 mm × 4 mm'
    """
    head = "1σ" if factor == 1.0 else f"1σ ×{factor:g} (drawn enlarged)"
    return head + ": " + " × ".join(_length(float(x)) for x in half_sizes)
