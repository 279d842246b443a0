"""The time-domain analyses on the system interface: sweeps with state hand-off (``sweep``; one point:
``point``), extrema and Poincaré sampling (``sampling``), the stroboscopic map and periodic orbits
(``periodic``), Lyapunov spectra by twin runs and Floquet (``lyapunov``) or compiled variational
equations (``variational``), how a point's spectrum is computed (``spectra``) and classified
(``classes``), jumps (``jumps``), a bifurcation diagram as tasks of a graph (``graph``) and input
signals (``inputs``)."""
