"""The world's up direction and the floor height, estimated from depth maps and poses.

Real RGB-D worlds are rarely z-up (the fixture's is y-up, others are tilted by the first
camera's pitch).  Horizontal surfaces (floor, table tops) share one normal, ``up``; walls are
vertical and usually the largest cluster of normals, so the search for that normal stays inside
a cone around a prior: the normal of the camera trajectory's plane when the trajectory is planar
(a robot, or a hand-held camera carried at a steady height), else the cameras' mean up vector
(biased by the camera's pitch: only a start and the sign).  The walls then make the last
correction: real sensors bend depth with range, and floors, always seen at a grazing angle, tilt
with it (the fixture's floor normals lean ~5 deg towards the view direction) while walls seen
frontally stay vertical.  :func:`alignment_transform` maps the world to z-up with the floor at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rnr.errors import DataError
from rnr.geometry import backproject, is_valid_pose, rotation_between, transform_points

_TARGET_WIDTH = 160
"""Depth maps are subsampled to about this width before plane fitting."""
_PATCH_PX = 6
"""Side of the square of subsampled pixels a local plane is fitted to (24 px of a 640-wide map: smaller
patches see the sensor's depth quantization steps, not the surface)."""
_FLAT = 0.1
"""A patch is planar when its smallest covariance eigenvalue is below this fraction of the middle one."""
_PRIOR_CONE_DEG = 40.0
"""The horizontal-normal mode is searched within this angle of the prior (walls lie 90 deg away)."""
_WALL_BAND_DEG = 10.0
"""Normals within this angle of horizontal count as vertical surfaces (walls, cabinet sides)."""
_MAX_REFINE_DEG = 10.0
"""Largest correction the walls may make to the horizontal-normal mode."""
_TRAJECTORY_AGREE_DEG = 15.0
"""A planar trajectory's normal and the estimate must agree to this angle, else the trajectory wins."""
_MIN_SUPPORT = 0.01
"""Fewer horizontal normals (fraction within 5 deg) than this means there is no usable horizontal surface."""
_FLOOR_CONE_DEG = 15.0
"""Normals within this angle of up belong to horizontal, up-facing surfaces (floor, table tops)."""
_BELOW_CAMERA_M = 0.1
"""The floor lies at least this far below the cameras' median height."""
_FLOOR_HALF_WIDTH_M = 0.1
# a height mode with this share of the up-facing points >= 0.4 m under it is a table, not the floor
# (far floor points of real sensors bend down by ~0.25 m: the fixture's read -0.5 m at 4-6 m for -0.27 m)
_UNDER_SURFACE_M = 0.4
_UNDER_SHARE = 0.05
"""Points within this height of the floor mode belong to the floor."""


@dataclass
class SurfaceSamples:
    """Local plane fits on depth maps, in the world frame.

    ``points`` [N, 3] patch centres; ``normals`` [N, 3] unit, oriented towards the camera that saw
    them; ``depth`` [N] camera z of the patch centre, metres.
    """

    points: np.ndarray
    normals: np.ndarray
    depth: np.ndarray


@dataclass
class UpEstimate:
    """``up`` [3] unit vector in world coordinates; ``support`` fraction of all surface normals within
    5 deg of +-up; ``trajectory_angle_deg`` angle from ``up`` to the normal of the camera trajectory's
    best-fit plane (NaN with fewer than 3 cameras); ``camera_angle_deg`` angle to the cameras' mean
    up vector (their -y axis); ``method`` how ``up`` was found and any fallback taken."""

    up: np.ndarray
    support: float
    trajectory_angle_deg: float
    camera_angle_deg: float
    method: str


@dataclass
class FloorEstimate:
    """``height`` of the floor along ``up`` (the plane up . X = height); ``support`` fraction of the
    near-range up-facing points below the cameras that lie within 0.1 m of it;
    ``camera_height_median`` median camera height above it, metres."""

    height: float
    support: float
    camera_height_median: float


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=np.float64) / np.linalg.norm(v)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(_unit(a), _unit(b)), -1.0, 1.0))))


def _frame_samples(depth_m: np.ndarray, K: np.ndarray, max_range_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Plane fits on one depth map [H, W] -> camera-frame patch centres [M, 3] and normals [M, 3]
    (towards the camera); patches must be fully valid, planar and nearer than ``max_range_m``."""
    step = max(1, round(depth_m.shape[1] / _TARGET_WIDTH))
    d = np.asarray(depth_m, dtype=np.float64)[::step, ::step]
    Ks = np.asarray(K, dtype=np.float64).copy()
    Ks[:2] /= step
    valid = np.isfinite(d) & (d > 0)
    pts = backproject(np.where(valid, d, 0.0), Ks)
    stride = _PATCH_PX // 2

    def box(img: np.ndarray) -> np.ndarray:
        out = cv2.boxFilter(img, cv2.CV_64F, (_PATCH_PX, _PATCH_PX), normalize=False, borderType=cv2.BORDER_CONSTANT)
        return out[stride::stride, stride::stride]

    count = box(valid.astype(np.float64))
    s1 = np.stack([box(pts[..., a]) for a in range(3)], axis=-1)
    s2 = np.stack([box(pts[..., a] * pts[..., b]) for a in range(3) for b in range(3)], axis=-1)
    full = count > _PATCH_PX * _PATCH_PX - 0.5
    mean = s1[full] / count[full][:, None]
    cov = s2[full].reshape(-1, 3, 3) / count[full][:, None, None] - mean[:, :, None] * mean[:, None, :]
    evals, evecs = np.linalg.eigh(cov)
    keep = (evals[:, 0] < _FLAT * evals[:, 1]) & (mean[:, 2] < max_range_m)
    mean, normals = mean[keep], evecs[keep, :, 0]
    normals *= -np.sign(np.sum(normals * mean, axis=1, keepdims=True))
    return mean, normals


def surface_samples(depths_m: list[np.ndarray], K: np.ndarray, poses: list[np.ndarray],
                    max_range_m: float) -> SurfaceSamples:
    """Local plane fits on every frame with a valid pose, in the world.

    ``depths_m`` [H, W] metres (0/NaN = none), ``K`` [3, 3] of those depth maps, ``poses`` 4x4
    camera-to-world.  Maps are subsampled to about 160 px wide; each sample is a 6x6-pixel patch.
    """
    if len(depths_m) != len(poses):
        raise ValueError(f"{len(depths_m)} depth maps but {len(poses)} poses")
    points, normals, depth = [np.zeros((0, 3))], [np.zeros((0, 3))], [np.zeros(0)]
    for d, T in zip(depths_m, poses, strict=True):
        if is_valid_pose(T):
            centres, frame_normals = _frame_samples(d, K, max_range_m)
            points.append(transform_points(T, centres))
            normals.append(frame_normals @ np.asarray(T, dtype=np.float64)[:3, :3].T)
            depth.append(centres[:, 2])
    return SurfaceSamples(np.concatenate(points), np.concatenate(normals), np.concatenate(depth))


def _support(normals: np.ndarray, axis: np.ndarray, cone_deg: float = 5.0) -> float:
    """Fraction of ``normals`` [N, 3] within ``cone_deg`` of +-``axis``."""
    return float(np.mean(np.abs(normals @ axis) > np.cos(np.radians(cone_deg)))) if len(normals) else 0.0


def _density_peak(normals: np.ndarray, prior: np.ndarray, radius_deg: float = _PRIOR_CONE_DEG,
                  bin_deg: float = 1.0, sigma_deg: float = 2.0) -> np.ndarray | None:
    """Densest axis of ``normals`` [N, 3] (sign ignored) within ``radius_deg`` of ``prior``: a smoothed
    2-D histogram of their angles about two axes perpendicular to the prior; None if none are inside."""
    e1 = _unit(np.cross(prior, np.eye(3)[np.argmin(np.abs(prior))]))
    e2 = np.cross(prior, e1)
    c = normals @ prior
    inside = np.abs(c) > np.cos(np.radians(radius_deg))
    if not inside.any():
        return None
    n = normals[inside] * np.sign(c[inside])[:, None]
    ang = np.degrees(np.arctan2(n @ np.stack([e1, e2], axis=1), (n @ prior)[:, None]))
    edges = np.arange(-radius_deg, radius_deg + bin_deg / 2, bin_deg)
    hist = cv2.GaussianBlur(np.histogram2d(ang[:, 0], ang[:, 1], bins=[edges, edges])[0], (0, 0), sigma_deg / bin_deg)
    i, j = np.unravel_index(np.argmax(hist), hist.shape)
    t1, t2 = np.radians(edges[i] + bin_deg / 2), np.radians(edges[j] + bin_deg / 2)
    return _unit(prior + np.tan(t1) * e1 + np.tan(t2) * e2)


def _mean_shift(normals: np.ndarray, start: np.ndarray, cones_deg: tuple[float, ...] = (8.0, 5.0, 3.0)) -> np.ndarray:
    """Refine an axis: the mean of the sign-aligned ``normals`` within a shrinking cone around it."""
    m = start
    for cone in cones_deg:
        for _ in range(20):
            c = normals @ m
            inside = np.abs(c) > np.cos(np.radians(cone))
            if not inside.any():
                return m
            new = _unit(np.sum(normals[inside] * np.sign(c[inside])[:, None], axis=0))
            moved = _angle_deg(new, m)
            m = new
            if moved < 0.01:
                break
    return m


def _refine_with_walls(normals: np.ndarray, up: np.ndarray, iterations: int = 5) -> tuple[np.ndarray, int]:
    """Tilt ``up`` so that vertical surfaces (normals within 10 deg of horizontal) become exactly vertical.

    Two or more wall directions fix ``up`` as the normal of their span; a single direction fixes
    one component only (``up`` loses its component along that wall normal).  Floors seen at a
    grazing angle carry the sensor's range-dependent depth bias, walls seen frontally much less.
    Returns (up, number of wall directions used: 0, 1 or 2).
    """
    directions = 0
    for _ in range(iterations):
        walls = normals[np.abs(normals @ up) < np.sin(np.radians(_WALL_BAND_DEG))]
        if len(walls) < 100:
            return up, directions
        evals, evecs = np.linalg.eigh(walls.T @ walls / len(walls))
        if evals[1] > 0.05 * evals[2]:
            new, directions = evecs[:, 0], 2
        else:
            new, directions = up - (up @ evecs[:, 2]) * evecs[:, 2], 1
        up = _unit(new * np.sign(new @ up))
    return up, directions


def _trajectory_plane(poses: list[np.ndarray]) -> tuple[np.ndarray | None, bool]:
    """Normal of the camera centres' best-fit plane (None with < 3 cameras), and whether the
    trajectory is planar: its smallest spread under 0.3 of the middle one, which exceeds 1 cm."""
    centres = np.array([np.asarray(T)[:3, 3] for T in poses])
    if len(centres) < 3:
        return None, False
    _, s, vt = np.linalg.svd(centres - centres.mean(axis=0), full_matrices=False)
    std = s / np.sqrt(len(centres))
    return vt[2], bool(std[1] > 0.01 and std[2] < 0.3 * std[1])


def _horizontal_up(normals: np.ndarray, prior: np.ndarray, prior_name: str) -> tuple[np.ndarray, str]:
    """Mode of the horizontal-surface normals near ``prior``, refined by the walls; the prior if none."""
    peak = _density_peak(normals, prior)
    if peak is None:
        return prior, f"{prior_name} (no surface normals within {_PRIOR_CONE_DEG:.0f} deg of it)"
    up_h = _mean_shift(normals, peak)
    support = _support(normals, up_h)
    if support < _MIN_SUPPORT:
        return prior, f"{prior_name} (horizontal-normal mode has support {support:.3f} only)"
    method = f"horizontal-normal mode (prior: {prior_name})"
    up, walls = _refine_with_walls(normals, up_h)
    if walls and _angle_deg(up, up_h) > _MAX_REFINE_DEG:
        return up_h, f"{method}; walls disagree by {_angle_deg(up, up_h):.1f} deg, not used"
    if walls:
        method += f", refined by {'one wall direction' if walls == 1 else 'two or more wall directions'}" \
                  f" ({_angle_deg(up, up_h):.1f} deg)"
    return up, method


def estimate_up(depths_m: list[np.ndarray], K: np.ndarray, poses: list[np.ndarray],
                max_range_m: float = 4.0) -> UpEstimate:
    """The world's up direction from depth maps [H, W] (metres), their ``K`` [3, 3] and poses 4x4.

    Horizontal surfaces' normals are found as the densest direction within 40 deg of a prior (the
    trajectory plane's normal if the trajectory is planar, else the cameras' mean up vector), then
    the walls make the final correction.  A planar trajectory that disagrees by more than 15 deg
    overrides the normals.  Frames with invalid poses are skipped.  ``up`` . mean camera up > 0.
    """
    valid = [np.asarray(T, dtype=np.float64) for T in poses if is_valid_pose(T)]
    if not valid:
        raise DataError(f"estimate_up: none of the {len(poses)} frames has a valid pose")
    cam_up = _unit(np.mean([-T[:3, 1] for T in valid], axis=0))
    traj, planar = _trajectory_plane(valid)
    if traj is not None:
        traj = traj * np.sign(traj @ cam_up)
    prior, prior_name = (traj, "trajectory plane") if planar else (cam_up, "camera mean up")
    normals = surface_samples(depths_m, K, poses, max_range_m).normals
    up, method = _horizontal_up(normals, prior, prior_name)
    if planar and _angle_deg(up, traj) > _TRAJECTORY_AGREE_DEG:
        method += f"; {_angle_deg(up, traj):.1f} deg from the planar trajectory: using the trajectory plane"
        up = traj
    up = up * np.sign(up @ cam_up)
    return UpEstimate(up=up, support=_support(normals, up),
                      trajectory_angle_deg=float("nan") if traj is None else _angle_deg(up, traj),
                      camera_angle_deg=_angle_deg(up, cam_up), method=method)


def _lowest_mode(h: np.ndarray, bin_m: float = 0.02, sigma_m: float = 0.03, min_share: float = 0.1) -> float:
    """Lowest peak of the heights ``h`` [N] whose mass within 0.1 m is at least ``min_share`` of the
    largest peak's (so that scattered points below the floor do not count as one)."""
    edges = np.arange(h.min() - 3 * sigma_m, h.max() + 3 * sigma_m + bin_m, bin_m)
    hist = np.histogram(h, bins=edges)[0].astype(np.float64)
    x = np.arange(-3 * sigma_m, 3 * sigma_m + bin_m / 2, bin_m)
    smooth = np.convolve(hist, np.exp(-0.5 * (x / sigma_m) ** 2), mode="same")
    peaks = [i for i in range(len(smooth)) if smooth[i] > 0 and smooth[i] >= smooth[max(i - 1, 0)]
             and smooth[i] >= smooth[min(i + 1, len(smooth) - 1)]]
    centres = edges[:-1] + bin_m / 2
    mass = np.array([np.sum(np.abs(h - centres[i]) < _FLOOR_HALF_WIDTH_M) for i in peaks])
    return float(centres[peaks[int(np.flatnonzero(mass >= min_share * mass.max())[0])]])


def estimate_floor(depths_m: list[np.ndarray], K: np.ndarray, poses: list[np.ndarray], up: np.ndarray,
                   near_range_m: float = 3.0, far_range_m: float = 10.0) -> FloorEstimate:
    """Height of the floor along ``up`` [3]: the lowest well-supported height mode of the up-facing
    surface points nearer than ``near_range_m`` (far depth bends) and at least 0.1 m below the
    cameras' median height; the height is the median of the points within 0.1 m of that mode.

    A level camera may see no floor at all in the near range, only table tops.  So the mode is
    checked against the up-facing points out to ``far_range_m``: if a sizeable share lies
    :data:`_UNDER_SURFACE_M` or more below it, it is a table, and the range is widened until the
    lowest mode has nothing substantial under it.
    """
    up = _unit(up)
    valid = [np.asarray(T, dtype=np.float64) for T in poses if is_valid_pose(T)]
    if not valid:
        raise DataError(f"estimate_floor: none of the {len(poses)} frames has a valid pose")
    cameras = np.array([T[:3, 3] @ up for T in valid])
    s = surface_samples(depths_m, K, poses, max(near_range_m, far_range_m))
    facing = s.normals @ up > np.cos(np.radians(_FLOOR_CONE_DEG))
    h_all, d_all = s.points[facing] @ up, s.depth[facing]
    below = h_all < np.median(cameras) - _BELOW_CAMERA_M
    h_all, d_all = h_all[below], d_all[below]
    ranges = [r for r in (near_range_m, 1.5 * near_range_m, 2 * near_range_m) if r < far_range_m] + [far_range_m]
    for r in ranges:
        h = h_all[d_all < r]
        if len(h) < 20:
            continue
        mode = _lowest_mode(h)
        under = np.sum(h_all < mode - _UNDER_SURFACE_M)
        if under < max(20, _UNDER_SHARE * len(h_all)) or r == ranges[-1]:
            on_floor = np.abs(h - mode) < _FLOOR_HALF_WIDTH_M
            height = float(np.median(h[on_floor]))
            return FloorEstimate(height=height, support=float(np.mean(on_floor)),
                                 camera_height_median=float(np.median(cameras - height)))
    raise DataError(f"estimate_floor: only {len(h_all)} up-facing points below the cameras within "
                    f"{far_range_m} m in {len(valid)} frames")


def alignment_transform(up: np.ndarray, floor_height: float) -> np.ndarray:
    """4x4 ``T`` mapping world points to a z-up world with the floor at z = 0: the minimal rotation
    taking ``up`` to +z, then z shifted by ``-floor_height``.  New poses are ``T @ T_wc``."""
    T = np.eye(4)
    T[:3, :3] = rotation_between(up, np.array([0.0, 0.0, 1.0]))
    T[2, 3] = -float(floor_height)
    return T
