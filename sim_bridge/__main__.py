"""The embedded simulator as a service: ``python -m sim_bridge``."""
import sys

from sge.runtime import main
from sim_bridge.config import SimConfig
from sim_bridge.node import SimNode

sys.exit(main("sim_bridge", SimConfig, SimNode))
