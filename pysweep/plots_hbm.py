"""Old name of ``pysweep.plots.hbm`` (kept so that existing imports keep working)."""
from pysweep.plots.hbm import *  # noqa: F403
