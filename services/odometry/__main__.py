import sys

from services.odometry.config import OdometryConfig
from services.odometry.node import OdometryNode
from sge.runtime import main

sys.exit(main("odometry", OdometryConfig, OdometryNode))
