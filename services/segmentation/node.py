from schemas import CameraInfo, LabelImage, RgbImage
from schemas.classes import CLASSES
from schemas.keys import CAMERA_INFO, LABELS, LABELS_GT, RGB
from services.segmentation.config import SegmentationConfig
from services.segmentation.core import FrameError, check_frame, model_labels, oracle_labels
from sge.bus import Bus
from sge.node import Node


class SegmentationNode(Node):
    """RGB in, labels out. The camera is a sensor stream (latest wins), so a frame that arrives while the
    network works replaces the one waiting: the network only ever sees the newest frame."""

    name = "segmentation"

    def __init__(self, bus: Bus, config: SegmentationConfig):
        super().__init__(bus, config)
        self.camera: CameraInfo | None = None
        self.running = _needs_restart(config)  # what this process runs, whatever later updates say
        if config.mode == "oracle":
            bus.subscribe(LABELS_GT, self.on_labels_gt)
            return
        from services.segmentation.inference import load_segmenter  # torch only where the model runs

        self.segmenter = load_segmenter(config.weights, CLASSES, config.device, config.backend, config.threads)
        self.log.info("model %s on %s (%s)", config.weights.name, self.segmenter.device, self.segmenter.name)
        bus.subscribe(CAMERA_INFO, self.on_camera_info)
        bus.subscribe(RGB, self.on_rgb)

    def reconfigure(self, config: SegmentationConfig) -> None:
        if _needs_restart(config) != self.running:
            self.counters["config_needs_restart"] += 1
            self.log.warning("mode, weights, device and backend apply at the next start")

    def on_labels_gt(self, gt: LabelImage) -> None:
        with self.timings.stage("segment"):
            labels = oracle_labels(gt)
        self.bus.publish(LABELS, labels)

    def on_camera_info(self, msg: CameraInfo) -> None:
        self.camera = msg

    def on_rgb(self, msg: RgbImage) -> None:
        c = self.config
        try:
            check_frame(msg.data, self.camera, c.blank_level, c.blank_contrast)
        except FrameError as e:
            self.count(f"dropped.{e.reason}", "dropped frame at %.3f: %s", msg.stamp, e)
            return
        with self.timings.stage("segment"):
            result = self.segmenter(msg.data)
        self.bus.publish(LABELS, model_labels(msg.header, result.labels, list(CLASSES),
                                              result.confidence if c.confidence else None))


def _needs_restart(config: SegmentationConfig) -> tuple:
    return config.mode, config.weights, config.device, config.backend
