"""Old name of ``pysweep.plots.timedomain`` (kept so that existing imports keep working)."""
from pysweep.plots.timedomain import *  # noqa: F403
