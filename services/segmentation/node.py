from schemas import LabelImage
from schemas.keys import LABELS, LABELS_GT
from services.segmentation.config import SegmentationConfig
from services.segmentation.core import oracle_labels
from sge.bus import Bus
from sge.node import Node


class SegmentationNode(Node):
    name = "segmentation"

    def __init__(self, bus: Bus, config: SegmentationConfig):
        super().__init__(bus, config)
        bus.subscribe(LABELS_GT, self.on_labels_gt)

    def on_labels_gt(self, gt: LabelImage) -> None:
        with self.timings.stage("segment"):
            labels = oracle_labels(gt)
        self.bus.publish(LABELS, labels)
