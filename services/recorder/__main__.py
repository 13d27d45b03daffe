import sys

from services.recorder.config import RecorderConfig
from services.recorder.node import RecorderNode
from sge.runtime import main

sys.exit(main("recorder", RecorderConfig, RecorderNode))
