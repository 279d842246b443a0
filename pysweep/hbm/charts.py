"""Former home of the stability chart, split at its seams: :mod:`pysweep.hbm.stability_chart` (the
chart), :mod:`pysweep.hbm.column_analysis`, :mod:`pysweep.hbm.batch_continuation` and
:func:`pysweep.hbm.floquet.batched_monodromy`. Re-exports only, for callers not yet moved
(``pysweep.paper``); delete once none imports it."""
from pysweep.hbm.batch_continuation import BatchBranches, batch_continuation
from pysweep.hbm.column_analysis import ColumnAnalysis, analyse_column
from pysweep.hbm.floquet import batched_monodromy
from pysweep.hbm.stability_chart import StabilityChart, stability_chart

__all__ = ["BatchBranches", "ColumnAnalysis", "StabilityChart", "analyse_column", "batch_continuation",
           "batched_monodromy", "stability_chart"]
