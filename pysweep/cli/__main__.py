import sys

from pysweep.cli import main

sys.exit(main())
