"""``python -m pysweep`` is the ``pysweep`` command."""
from pysweep.cli import main

raise SystemExit(main())
