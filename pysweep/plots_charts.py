"""Old name of ``pysweep.plots.charts`` (kept so that existing imports keep working)."""
from pysweep.plots.charts import *  # noqa: F403
