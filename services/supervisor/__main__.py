import sys

from services.supervisor.config import SupervisorConfig
from services.supervisor.node import SupervisorNode
from sge.runtime import main

sys.exit(main("supervisor", SupervisorConfig, SupervisorNode))
