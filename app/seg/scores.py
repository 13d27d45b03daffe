"""Segmentation scores from a confusion matrix (rows: truth, columns: prediction)."""

from __future__ import annotations

import numpy as np


def confusion(truth: np.ndarray, pred: np.ndarray, n: int) -> np.ndarray:
    return np.bincount(truth.ravel().astype(np.int64) * n + pred.ravel(), minlength=n * n).reshape(n, n)


def iou(conf: np.ndarray) -> np.ndarray:
    """Per-class IoU; NaN for a class neither present nor predicted."""
    tp = np.diag(conf).astype(float)
    union = conf.sum(0) + conf.sum(1) - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, tp / union, np.nan)


def mean_iou(conf: np.ndarray) -> float:
    """Mean IoU over the classes present in the truth."""
    present = conf.sum(1) > 0
    return float(np.nanmean(iou(conf)[present])) if present.any() else float("nan")


def binary_iou(conf: np.ndarray, member: np.ndarray) -> float:
    """IoU of the class group ``member`` (boolean per class) against the rest."""
    tp = conf[np.ix_(member, member)].sum()
    union = conf[member].sum() + conf[:, member].sum() - tp
    return float(tp / union) if union else float("nan")


def traversable_mask() -> np.ndarray:
    """Per class of the schema's table: traversable to the sampler (ground, trail, tunnel_floor)."""
    from schemas.classes import CLASSES
    from services.sampler.config import simulator_roles

    roles = simulator_roles()
    return np.array([roles[c].role == "traversable" for c in CLASSES])
