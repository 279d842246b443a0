"""Former name of ``pysweep.lyapunov_chart`` (the Lyapunov chart); kept so that old imports work."""
from pysweep.lyapunov_chart import CLASSES, DIRECTIONS, FAILED, ChartResult, chart_column, class_code, lyapunov_chart

__all__ = ["CLASSES", "DIRECTIONS", "FAILED", "ChartResult", "chart_column", "class_code", "lyapunov_chart"]
