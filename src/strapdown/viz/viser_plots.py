"""uPlot charts of user-selected channels with the current time marked.

The marker is a vertical line drawn as a third kind of series: two extra x
samples at the current time carry the line's bottom and top, every data series
is NaN there and spans the gap (``spanGaps``), so moving the marker re-sends
only the decimated chart data (≈ 1500 points), a few times per second.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import scene
from .viser_model import CHANNELS, Result

__all__ = ["Chart", "chart_data"]

COLORS = ("#d62728", "#2ca02c", "#1f77b4", "#9467bd")
MAX_POINTS = 1500


def chart_data(res: Result, channel: str, t_now: float, max_points: int = MAX_POINTS
               ) -> tuple[tuple[np.ndarray, ...], tuple[str, ...], str] | None:
    """Decimated (display-only) chart arrays with the time marker inserted.

    Returns
    -------
    (data, labels, unit) or None
        ``data = (t, y₁, …, y_k, marker)``, all 1-D of equal length; None when the
        channel is not available for this trial (e.g. no magnetometer).
    """
    labels, get, unit = CHANNELS[channel]
    y = get(res)
    if y is None:
        return None
    t = res.time
    idx = scene.decimate_indices(len(t), max_points)
    td, yd = t[idx], np.asarray(y, float)[idx]
    finite = yd[np.isfinite(yd)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if hi - lo < 1e-12:
        lo, hi = lo - 1.0, hi + 1.0
    j = int(np.searchsorted(td, t_now))
    tt = np.concatenate([td[:j], [t_now, t_now], td[j:]])
    cols = [np.concatenate([yd[:j, i], [np.nan, np.nan], yd[j:, i]]) for i in range(yd.shape[1])]
    marker = np.full(len(tt), np.nan)
    marker[j], marker[j + 1] = lo, hi
    return (tt, *cols, marker), labels, unit


class Chart:
    """One chart in a GUI container with a channel dropdown.

    Parameters
    ----------
    gui : viser GuiApi
        ``client.gui`` of the tab.
    initial : str
        Channel shown first (a key of :data:`CHANNELS`).
    """

    def __init__(self, gui: Any, initial: str, container: Any, order: float | None = None) -> None:
        self.gui = gui
        self.container = container  # uPlot handles are re-created later: they must land in the same tab
        self.dropdown = gui.add_dropdown("Channel", tuple(CHANNELS), initial_value=initial, order=order)
        self.plot: Any = None
        self.channel = initial
        self._key: tuple | None = None

    def show(self, res: Result, t_now: float) -> None:
        """Draw (or redraw with the marker moved) for ``res`` at time ``t_now`` (s)."""
        self.channel = self.dropdown.value
        out = chart_data(res, self.channel, t_now)
        if out is None:
            if self.plot is not None:
                self.plot.visible = False
            return
        data, labels, unit = out
        key = (id(res), self.channel)
        if self.plot is not None and key == self._key:
            self.plot.data = data
            self.plot.visible = True
            return
        if self.plot is not None:
            self.plot.remove()
        series = (
            {"label": "t (s)"},
            *({"label": f"{lab} ({unit})" if unit else lab, "stroke": COLORS[i % 4], "width": 1.5,
               "spanGaps": True} for i, lab in enumerate(labels)),
            {"label": "now", "stroke": "#000000", "width": 1.0, "spanGaps": False, "points": {"show": False}},
        )
        with self.container:
            self.plot = self.gui.add_uplot(
                data, series, title=self.channel, scales={"x": {"time": False}}, aspect=1.6,
                order=self.dropdown.order + 0.01,
            )
        self._key = key
