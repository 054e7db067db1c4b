"""``python -m helifmu.cosim``: ``helifmu-loop``."""
import sys

from .cli import main

sys.exit(main())
