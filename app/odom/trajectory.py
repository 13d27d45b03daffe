"""Trajectory errors of an odometry estimate against ground truth (4 x 4 poses at the same times)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KITTI_LENGTHS = (100, 200, 300, 400, 500, 600, 700, 800)  # m, segments of the KITTI odometry benchmark
SHORT_LENGTHS = (10, 20, 40, 80)  # m, for paths shorter than KITTI's first segment
SEGMENT_START_STEP = 10  # every 10th pose starts segments, as the KITTI devkit does


@dataclass
class Errors:
    distance: float  # m driven (ground truth)
    ate_rmse_pct: float  # RMSE of position error, % of the distance
    drift_pct: float  # final position error, % of the distance
    rte_pct: float  # KITTI relative translation error over segments, %
    lengths: tuple[int, ...]  # segment lengths the RTE averaged
    error: np.ndarray  # position error at every pose, m
    along: np.ndarray  # distance driven at every pose, m

    def line(self, ms_p50: float) -> str:
        return (f"ate_rmse_pct={self.ate_rmse_pct:.3f} drift_pct={self.drift_pct:.3f} "
                f"rte_pct={self.rte_pct:.3f} ms_p50={ms_p50:.2f}")


def path_length(poses: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1))])


def kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotation r minimising |target - r @ source| over (N, 3) rows (both centred by the caller or not)."""
    u, _, vt = np.linalg.svd(target.T @ source)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def body_motions(poses: np.ndarray) -> np.ndarray:
    """Each step's rotation vector and translation in the sensor's own frame, (2 (N - 1), 3): both turn
    with the sensor's mounting. A ground robot turns about one axis only, so the rotations alone leave
    the mounting free about it; the translations (mostly forward) fix it."""
    from scipy.spatial.transform import Rotation

    relative = np.linalg.inv(poses[:-1]) @ poses[1:]
    return np.vstack([Rotation.from_matrix(relative[:, :3, :3]).as_rotvec(), relative[:, :3, 3]])


def align(estimate: np.ndarray, truth: np.ndarray, other_frame: bool) -> np.ndarray:
    """The estimate in the truth's frame. By default both start at the same pose (drift from the start);
    ``other_frame``: the truth is another sensor's, so the sensor rotation is found from the steps'
    motions and the trajectory is fitted (rotation and offset) to the truth's positions."""
    if not other_frame:
        return truth[0] @ np.linalg.inv(estimate[0]) @ estimate
    x = np.eye(4)
    x[:3, :3] = kabsch(body_motions(estimate), body_motions(truth))
    est = estimate @ np.linalg.inv(x)
    est = np.linalg.inv(est[0]) @ est
    gt = np.linalg.inv(truth[0]) @ truth
    p, q = est[:, :3, 3], gt[:, :3, 3]
    fit = np.eye(4)
    fit[:3, :3] = kabsch(p - p.mean(0), q - q.mean(0))
    fit[:3, 3] = q.mean(0) - fit[:3, :3] @ p.mean(0)
    return truth[0] @ fit @ est


def errors(estimate: np.ndarray, truth: np.ndarray, other_frame: bool = False) -> Errors:
    if len(estimate) != len(truth) or len(truth) < 2:
        raise ValueError(f"need two or more poses of each at the same times, got {len(estimate)} and {len(truth)}")
    est = align(estimate, truth, other_frame)
    along = path_length(truth)
    distance = float(along[-1])
    if distance <= 0:
        raise ValueError("the ground truth does not move: no error per distance")
    error = np.linalg.norm(est[:, :3, 3] - truth[:, :3, 3], axis=1)
    lengths = tuple(n for n in KITTI_LENGTHS if n < distance) or tuple(n for n in SHORT_LENGTHS if n < distance)
    return Errors(distance, 100 * float(np.sqrt(np.mean(error**2))) / distance, 100 * float(error[-1]) / distance,
                  relative_error(est, truth, along, lengths), lengths, error, along)


def relative_error(est: np.ndarray, truth: np.ndarray, along: np.ndarray, lengths: tuple[int, ...]) -> float:
    """Mean over segments of |translation of (truth motion)^-1 (estimated motion)| / length, in %."""
    ratios = []
    for start in range(0, len(truth), SEGMENT_START_STEP):
        for length in lengths:
            end = int(np.searchsorted(along, along[start] + length))
            if end >= len(truth):
                continue
            truth_motion = np.linalg.inv(truth[start]) @ truth[end]
            est_motion = np.linalg.inv(est[start]) @ est[end]
            ratios.append(np.linalg.norm((np.linalg.inv(truth_motion) @ est_motion)[:3, 3]) / length)
    return 100 * float(np.mean(ratios)) if ratios else float("nan")


def plot(path, estimate: np.ndarray, truth: np.ndarray, result: Errors, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    est = align(estimate, truth, other_frame=False)
    fig, (top, err) = plt.subplots(1, 2, figsize=(12, 5))
    top.plot(truth[:, 0, 3], truth[:, 1, 3], "k-", lw=1, label="ground truth")
    top.plot(est[:, 0, 3], est[:, 1, 3], "r-", lw=1, label="estimate")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.legend()
    top.set_title(title)
    err.plot(result.along, result.error, "r-", lw=1)
    err.set_xlabel("distance driven (m)")
    err.set_ylabel("position error (m)")
    err.set_title(f"ATE RMSE {result.ate_rmse_pct:.2f} %, drift {result.drift_pct:.2f} %, RTE {result.rte_pct:.2f} %")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
