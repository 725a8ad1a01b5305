"""Checking goal poses against the mapping drive's own frames (an addition to the paper's RNR-Nav).

The occupancy check (:mod:`rnr.navigation.goal_check`) tells poses apart by geometry only, so it cannot
choose between the two ends of a symmetric corridor, and a goal image from another building still fits
*some* pose where walls stand.  The mapping drive that built the maps also recorded RGB-D keyframes
with their poses (a real robot's mapping bag has them too).  Seen from the right pose, the goal image's
points are points those keyframes saw: at the same depth and in the same colour.

:class:`KeyframeAppearance` scores a goal pose by its **photometric share**:

1. **Goal points**: the goal depth's valid pixels whose world height under the known mount lies above
   ``goal_photo_min_height`` (the floor looks alike everywhere), evenly thinned to at most
   ``goal_photo_points``, with their colours in [0, 1].
2. **Projection**: at a candidate pose each point is projected into every keyframe (nearest pixel, with
   :mod:`rnr.geometry`'s conventions).  A keyframe *sees* the point when it falls inside its image in front
   of the camera and the keyframe's depth there agrees with the point's to ``goal_photo_depth_tol_m * (1 + z)``
   (occlusion test).
3. **Share**: the share of goal points that some keyframe sees with a colour within ``goal_photo_tau``
   (mean absolute difference over the three channels).

``photometric_share_reference`` is the plain per-point, per-keyframe loop the vectorised
:meth:`KeyframeAppearance.share` is tested against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rnr.config import NavigationConfig
from rnr.data.store import SceneFrames
from rnr.geometry import backproject, project, transform_points
from rnr.localization.pose import CameraTilt, pose_matrix


@dataclass
class GoalPoints:
    """Goal pixels in the goal camera's frame: ``camera`` [P, 3] metres (x right, y down, z forward) and
    their ``colour`` [P, 3] in [0, 1]."""

    camera: np.ndarray
    colour: np.ndarray

    def __len__(self) -> int:
        return len(self.camera)


def goal_points(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray, tilt: CameraTilt, cfg: NavigationConfig
                ) -> GoalPoints:
    """The goal image's points for the check: ``rgb`` [H, W, 3] uint8, ``depth`` [H, W] metres (0 / non-finite
    invalid), ``K`` [3, 3], the mount ``tilt``; heights are taken in the map's floor-at-0 world."""
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    cam = backproject(np.where(valid, d, 0.0), K)[valid]  # [Q, 3]
    height = transform_points(pose_matrix(np.zeros(3), tilt), cam)[:, 2]
    keep = np.nonzero(height > cfg.goal_check.goal_photo_min_height)[0]
    if len(keep) > cfg.goal_check.goal_photo_points:
        keep = keep[np.linspace(0, len(keep) - 1, cfg.goal_check.goal_photo_points).round().astype(np.int64)]
    colour = np.asarray(rgb, dtype=np.float64)[valid][keep] / 255.0
    return GoalPoints(cam[keep], colour)


def _pixels(uv: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest pixels of projected ``uv`` [..., 2] (NaN behind the camera) -> (column, row, inside the image)."""
    pix = np.rint(np.nan_to_num(uv, nan=-1.0)).astype(np.int64)
    inside = np.isfinite(uv).all(-1) & (pix[..., 0] >= 0) & (pix[..., 0] < width) & \
        (pix[..., 1] >= 0) & (pix[..., 1] < height)
    return np.clip(pix[..., 0], 0, width - 1), np.clip(pix[..., 1], 0, height - 1), inside


class KeyframeAppearance:
    """The mapping drive's keyframes: ``rgb`` [N, H, W, 3] uint8, ``depth`` [N, H, W] metres (0 invalid),
    camera-to-world ``poses`` [N, 4, 4] in the map's world, shared intrinsics ``K`` [3, 3]."""

    def __init__(self, rgb: np.ndarray, depth: np.ndarray, poses: np.ndarray, K: np.ndarray, cfg: NavigationConfig):
        rgb, depth, poses = np.asarray(rgb), np.asarray(depth, dtype=np.float32), np.asarray(poses, np.float64)
        if rgb.ndim != 4 or rgb.shape[-1] != 3 or depth.shape != rgb.shape[:3] or poses.shape != (len(rgb), 4, 4):
            raise ValueError(f"KeyframeAppearance: rgb [N, H, W, 3], depth [N, H, W] and poses [N, 4, 4] must agree; "
                             f"got {rgb.shape}, {depth.shape}, {poses.shape}")
        if len(rgb) == 0:
            raise ValueError("KeyframeAppearance: no keyframes")
        self.rgb = rgb.astype(np.float32) / 255.0
        self.depth = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
        self.T_cw = np.linalg.inv(poses)
        self._rotations = np.ascontiguousarray(self.T_cw[:, :3, :3].transpose(2, 0, 1).reshape(3, -1))
        """[3, N * 3]: ``world [P, 3] @ this`` is every keyframe's rotation of the points in one matrix product."""
        self.K = np.asarray(K, dtype=np.float64)
        self.cfg = cfg

    @classmethod
    def from_scene(cls, scene: SceneFrames, cfg: NavigationConfig) -> KeyframeAppearance:
        """Every frame of a stored scene (``data/jackal/<env>/mapping.npz``: the mapping bag, resized)."""
        return cls(scene.rgb, scene.depth_m, scene.poses, scene.K, cfg)

    def __len__(self) -> int:
        return len(self.rgb)

    def share(self, poses_xya: np.ndarray, points: GoalPoints, tilt: CameraTilt) -> np.ndarray:
        """Photometric share [M] in [0, 1] of ``points`` at each planar goal pose ``poses_xya`` [M, 3]."""
        poses_xya = np.asarray(poses_xya, dtype=np.float64).reshape(-1, 3)
        if len(points) == 0:
            return np.zeros(len(poses_xya))
        T_wc = pose_matrix(poses_xya, tilt).reshape(-1, 4, 4)
        N, H, W = self.depth.shape
        K, tau, tol = self.K, self.cfg.goal_check.goal_photo_tau, self.cfg.goal_check.goal_photo_depth_tol_m
        first = (np.arange(N) * (H * W))[:, None]  # [N, 1] each keyframe's first pixel in the flat arrays
        depth, rgb = self.depth.reshape(-1), self.rgb.reshape(-1, 3)
        out = np.empty(len(poses_xya))
        for m, T in enumerate(T_wc):
            world = transform_points(T, points.camera)  # [P, 3]
            # [N, P, 3]: R_n world_p + t_n for every keyframe n (one matrix product; einsum took 37 ms per pose)
            cam = (world @ self._rotations).reshape(len(world), N, 3).transpose(1, 0, 2) + self.T_cw[:, None, :3, 3]
            uv, z = project(cam, K)
            iu, iv, inside = _pixels(uv, W, H)
            flat = first + iv * W + iu  # [N, P]
            d = depth[flat]
            n, p = np.nonzero(inside & (d > 0) & (np.abs(d - z) <= tol * (1.0 + z)))  # the (keyframe, point) seen
            # the colour test only where the depth agrees (a few per cent of the pairs): the same comparisons
            diff = np.abs(rgb[flat[n, p]] - points.colour[p]).mean(-1)
            confirmed = np.zeros(len(world), dtype=bool)
            confirmed[p[diff <= tau]] = True
            out[m] = confirmed.mean()
        return out


def photometric_share_reference(appearance: KeyframeAppearance, pose_xya: np.ndarray, points: GoalPoints,
                                tilt: CameraTilt) -> float:
    """Plain loops over points and keyframes: the share :meth:`KeyframeAppearance.share` computes for one pose."""
    if len(points) == 0:
        return 0.0
    T = pose_matrix(np.asarray(pose_xya, dtype=np.float64), tilt)
    K, cfg = appearance.K, appearance.cfg
    N, H, W = appearance.depth.shape
    confirmed = 0
    for p, colour in zip(points.camera, points.colour, strict=True):
        world = T[:3, :3] @ p + T[:3, 3]
        for n in range(N):
            c = appearance.T_cw[n, :3, :3] @ world + appearance.T_cw[n, :3, 3]
            if c[2] <= 0:
                continue
            u = int(round(c[0] / c[2] * K[0, 0] + K[0, 2]))
            v = int(round(c[1] / c[2] * K[1, 1] + K[1, 2]))
            if not (0 <= u < W and 0 <= v < H):
                continue
            d = float(appearance.depth[n, v, u])
            if d <= 0 or abs(d - c[2]) > cfg.goal_check.goal_photo_depth_tol_m * (1.0 + c[2]):
                continue
            if float(np.abs(appearance.rgb[n, v, u] - colour).mean()) <= cfg.goal_check.goal_photo_tau:
                confirmed += 1
                break
    return confirmed / len(points)
