import sys

from services.segmentation.config import SegmentationConfig
from services.segmentation.node import SegmentationNode
from sge.runtime import main

sys.exit(main("segmentation", SegmentationConfig, SegmentationNode))
