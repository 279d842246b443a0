"""pysweep's figures: one style (``pysweep.plots.style``) and one module per figure family —
``timedomain`` (bifurcation diagrams, phase portraits), ``charts`` (Lyapunov charts, parametric
studies), ``hbm`` (frequency responses, Floquet stability charts)."""
from pysweep.plots.charts import lyapunov_chart_figure, plot_lyapunov_chart, plot_study_charts, study_charts_figure
from pysweep.plots.hbm import frf_figure, plot_frf, plot_stability_chart, stability_chart_figure
from pysweep.plots.style import pyplot, save_figure
from pysweep.plots.timedomain import bifurcation_figure, phase_figure, plot_bifurcation, plot_phase, plot_phase_grid

__all__ = ["bifurcation_figure", "frf_figure", "lyapunov_chart_figure", "phase_figure", "plot_bifurcation",
           "plot_frf", "plot_lyapunov_chart", "plot_phase", "plot_phase_grid", "plot_stability_chart",
           "plot_study_charts", "pyplot", "save_figure", "stability_chart_figure", "study_charts_figure"]
