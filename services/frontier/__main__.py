import sys

from services.frontier.config import FrontierConfig
from services.frontier.node import FrontierNode
from sge.runtime import main

sys.exit(main("frontier", FrontierConfig, FrontierNode))
