"""The model's equations as functions: generated from the compiled Modelica model
(``modelfunctions``) or an FMU's Model Exchange derivatives (``fmufunctions``)."""
