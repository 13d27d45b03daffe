import sys

from services.validator.config import ValidatorConfig
from services.validator.node import ValidatorNode
from sge.runtime import main

sys.exit(main("validator", ValidatorConfig, ValidatorNode))
