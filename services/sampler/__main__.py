import sys

from services.sampler.config import SamplerConfig
from services.sampler.node import SamplerNode
from sge.runtime import main

sys.exit(main("sampler", SamplerConfig, SamplerNode))
