import sys

from services.planner.config import PlannerConfig
from services.planner.node import PlannerNode
from sge.runtime import main

sys.exit(main("planner", PlannerConfig, PlannerNode))
