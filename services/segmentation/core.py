"""Oracle segmentation: the simulator's ground-truth labels, restamped as the segmentation output."""

from schemas import Header, LabelImage


def oracle_labels(gt: LabelImage) -> LabelImage:
    return LabelImage(header=Header(stamp=gt.stamp, frame_id=gt.header.frame_id, seq=gt.header.seq),
                      data=gt.data, classes=gt.classes)
