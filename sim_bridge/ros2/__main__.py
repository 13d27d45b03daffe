import sys

from sge.runtime import main
from sim_bridge.ros2.config import Ros2Config
from sim_bridge.ros2.node import Ros2BridgeNode

sys.exit(main("ros2_bridge", Ros2Config, Ros2BridgeNode))
