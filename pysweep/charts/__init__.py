"""Charts over a parameter grid: Lyapunov charts, the Floquet stability chart, the analysis
of one continuation column, events located by refinement."""
