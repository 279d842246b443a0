"""Old home of the figure set-up; the figure style now lives in ``pysweep.plots.style``
(``pyplot``, ``save_figure`` re-exported here so that existing imports keep working)."""
from __future__ import annotations

from pysweep.plots.style import pyplot, save_figure

__all__ = ["pyplot", "save_figure"]
