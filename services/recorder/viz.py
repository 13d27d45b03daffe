"""``python -m services.recorder.viz``: the live view alone, as its own service."""

import sys

from services.recorder.config import VizConfig
from services.recorder.node import VizNode
from sge.runtime import main

if __name__ == "__main__":
    sys.exit(main("viz", VizConfig, VizNode))
