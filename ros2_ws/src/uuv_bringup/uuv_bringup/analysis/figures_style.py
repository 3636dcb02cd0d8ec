"""
How the figures tell vehicles apart: a legend for a few, a colour map with a colour bar for many.

:class:`VehicleColours` gives every figure of a bag the same colour per vehicle: the tab10
colours and a legend entry each for at most :data:`LEGEND_MAX_VEHICLES` vehicles, beyond
that a sequential colour map over the vehicle index (neighbouring slots of a line abreast
get neighbouring colours) and one colour bar; legends go outside the axes, so they never
cover a curve. :func:`fit_limits` fits a planar plot's axes to what it draws.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ['LEGEND_MAX_VEHICLES', 'DPI', 'VehicleColours', 'legend_outside', 'data_limits',
           'fit_limits', 'with_vehicle_legend', 'save']

LEGEND_MAX_VEHICLES = 6
"""Up to this many vehicles the figures name each in a legend; beyond, a colour bar."""

_CMAP = 'viridis'
_CMAP_TOP = 0.92  # the map's top end (pale yellow) is hard to see on white


class VehicleColours:
    """The colour of vehicles 1..n and how a figure says which is which."""

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.many = self.n > LEGEND_MAX_VEHICLES
        self._cmap = plt.get_cmap(_CMAP)

    def __call__(self, index: int):
        """Return the colour of vehicle ``index`` (1-based)."""
        if not self.many:
            return plt.get_cmap('tab10')((index - 1) % 10)
        return self._cmap(_CMAP_TOP * (index - 1) / max(1, self.n - 1))

    def label(self, name: str) -> str | None:
        """Return a line's legend label: the vehicle's name for a few, none for many."""
        return None if self.many else name

    def colour_bar(self, fig, axes, label: str = 'vehicle i (uuv_i)', cax=None):
        """Add the colour bar of the vehicle index beside ``axes`` (or into ``cax``)."""
        cmap = matplotlib.colors.ListedColormap(
            [self(i) for i in range(1, self.n + 1)])
        norm = matplotlib.colors.BoundaryNorm(np.arange(0.5, self.n + 1.5), cmap.N)
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=norm)
        step = max(1, int(np.ceil(self.n / 10)))
        ticks = sorted({1, self.n, *range(step, self.n + 1, step)})
        if cax is not None:
            return fig.colorbar(sm, cax=cax, label=label, ticks=ticks)
        return fig.colorbar(sm, ax=axes, label=label, ticks=ticks, fraction=0.04, pad=0.02)


def legend_outside(ax, handles=None, labels=None, fontsize: float = 8, **kw):
    """Place ``ax``'s legend to the right of the axes (upper left corner at its top right)."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    return ax.legend(handles, labels, fontsize=fontsize, loc='upper left',
                     bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def with_vehicle_legend(fig, axes, colours: VehicleColours, legend_ax=None) -> None:
    """Name the vehicles: the colour bar beside ``axes`` (many) and the legend outside."""
    legend_ax = legend_ax if legend_ax is not None else np.ravel(axes)[0]
    if colours.many:
        colours.colour_bar(fig, list(np.ravel(axes)))
    legend_outside(legend_ax)


def data_limits(xy: Sequence[np.ndarray], margin: float = 0.05,
                min_span: float = 1.0) -> tuple[float, float, float, float]:
    """
    Return the box (x0, x1, y0, y1) of the points ``xy`` (arrays (., 2)) plus ``margin``.

    The margin is a share of the larger span (at least ``min_span``, m); NaN points are
    skipped; (0, 1, 0, 1) if none is left.
    """
    pts = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 2) for p in xy])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        return 0.0, 1.0, 0.0, 1.0
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * max(float(np.max(hi - lo)), min_span)
    return lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad


def fit_limits(ax, xy: Sequence[np.ndarray], margin: float = 0.05,
               min_span: float = 1.0) -> tuple[float, float, float, float]:
    """Set ``ax``'s limits to :func:`data_limits` of ``xy`` and return them."""
    x0, x1, y0, y1 = data_limits(xy, margin, min_span)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    return x0, x1, y0, y1


DPI = 110
"""Resolution of every PNG (dots per inch)."""


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at :data:`DPI`, close it and return the path."""
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return Path(path)
