"""``python -m helifmu.export``: the command ``helifmu-export``."""
import sys

from .cli import main

sys.exit(main())
