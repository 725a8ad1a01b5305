"""A simulated Jackal UGV with a Kinect v1 in a synthetic scene (Section IV-C's robot, in simulation).

The robot is a rectangle ``cfg.robot.robot_length x cfg.robot.robot_width`` centred on its planar pose
``(x, y, alpha)`` (alpha: heading from +x towards +y).  The camera sits above that centre on a fixed
mount (height ``cfg.robot.camera_height``, pitch ``cfg.robot.camera_pitch_deg``), looking along alpha, so the
camera's planar pose is the robot's pose.  Its images are rendered directly at the size a resize to
focal ``focal`` gives (Kinect 640x480 at fx 525 -> 152 x 113 at f = 128 with the 2-pixel crop), with
the intrinsics scaled the same way (:func:`rnr.data.resize.resized_camera`); depth gets Kinect-like
noise, holes at occlusion edges and the sensor's range limits.

Actions (:class:`~rnr.navigation.actions.Action`) move the true pose by the commanded amount plus
actuation noise; the motion is swept in steps of at most 5 cm / 5 degrees and stops at the last pose
whose exact footprint rectangle touches no wall or obstacle (obstacles of any height block, as in
``Scene.occupancy_grid``).  Wheel odometry reports the motion actually made, as a body-frame delta
(:func:`rnr.localization.pose.body_delta`), with relative errors of std ``cfg.sim.odometry_drift`` on the
travel and on the turn.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from rnr.config import NavigationConfig, SyntheticConfig
from rnr.data.resize import ResizedCamera, resized_camera
from rnr.data.synthetic import Scene, apply_depth_noise, poses_from_angles
from rnr.data.synthetic_geometry import Landmark, Layout
from rnr.localization.pose import CameraTilt, apply_delta, body_delta, wrap_angle
from rnr.navigation.actions import Action

_SWEEP_M = 0.05  # the largest translation between two collision checks of one motion
_SWEEP_RAD = math.radians(5.0)  # the largest rotation between two collision checks


def kinect_intrinsics(cfg: NavigationConfig) -> np.ndarray:
    """K [3, 3] of the full-resolution Kinect v1 colour/depth camera (registered, shared)."""
    s = cfg.sim
    return np.array([[s.kinect_fx, 0.0, s.kinect_cx], [0.0, s.kinect_fy, s.kinect_cy], [0.0, 0.0, 1.0]])


def kinect_camera(cfg: NavigationConfig, focal: float, crop: int = 0) -> ResizedCamera:
    """The Kinect's view resampled to fx = fy = ``focal`` less ``crop`` pixels a side (K and (W, H))."""
    K = kinect_intrinsics(cfg)
    if abs(focal - cfg.sim.kinect_fx) < 1e-9 and abs(focal - cfg.sim.kinect_fy) < 1e-9 and crop == 0:
        return ResizedCamera(K=K, size=(cfg.sim.kinect_width, cfg.sim.kinect_height))
    return resized_camera(K, (cfg.sim.kinect_width, cfg.sim.kinect_height), focal, crop)


def camera_pose(pose_xya: np.ndarray, tilt: CameraTilt) -> np.ndarray:
    """Camera-to-world ``T_wc`` [..., 4, 4] of robot poses ``pose_xya`` [..., 3] with the mount ``tilt``."""
    p = np.asarray(pose_xya, np.float64).reshape(-1, 3)
    n = len(p)
    pos = np.column_stack([p[:, :2], np.full(n, tilt.height)])
    T = poses_from_angles(pos, p[:, 2], np.full(n, tilt.pitch), np.full(n, tilt.roll))
    return T.reshape(*np.shape(pose_xya)[:-1], 4, 4)


def kinect_depth(depth_m: np.ndarray, cfg: NavigationConfig, rng: np.random.Generator) -> np.ndarray:
    """Kinect-like float32 depth [H, W] (metres, 0 = invalid) from noise-free z-depth: noise of std
    ``cfg.sim.depth_noise * z^2``, millimetre steps, holes at occlusion edges, 0 outside
    ``[cfg.sim.depth_min_m, cfg.sim.depth_max_m]``."""
    noise = SyntheticConfig(depth_noise=cfg.sim.depth_noise, edge_hole_prob=cfg.sim.edge_hole_prob,
                            max_depth_m=cfg.sim.depth_max_m)
    out = apply_depth_noise(depth_m, noise, rng)
    out[out < cfg.sim.depth_min_m] = 0
    return out


# --------------------------------------------------------------------------- footprint collisions




def footprint_collides(layout: Layout, pose_xya: np.ndarray, length: float, width: float) -> np.ndarray:
    """[...] whether the exact footprint rectangle at each pose overlaps (or touches) a wall or the
    floor footprint of an obstacle, or its centre lies outside every room and door opening.

    Boxes: separating-axis test on the two box axes and the two footprint axes; cylinders: the
    distance from the axis to the rectangle."""
    lo, hi, cyl, inside = layout._footprints
    p = np.asarray(pose_xya, np.float64).reshape(-1, 3)
    a, b = length / 2, width / 2
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]  # e1 = (c, s) forward, e2 = (-s, c) left
    hit = np.zeros(len(p), bool)
    if len(lo):
        m, h = (lo + hi) / 2, (hi - lo) / 2  # [B, 2]
        dx, dy = m[None, :, 0] - p[:, :1], m[None, :, 1] - p[:, 1:2]  # [P, B]
        sep = np.abs(dx) > h[None, :, 0] + a * np.abs(c) + b * np.abs(s)
        sep |= np.abs(dy) > h[None, :, 1] + a * np.abs(s) + b * np.abs(c)
        sep |= np.abs(dx * c + dy * s) > a + h[None, :, 0] * np.abs(c) + h[None, :, 1] * np.abs(s)
        sep |= np.abs(-dx * s + dy * c) > b + h[None, :, 0] * np.abs(s) + h[None, :, 1] * np.abs(c)
        hit |= (~sep).any(axis=1)
    if len(cyl):
        dx, dy = cyl[None, :, 0] - p[:, :1], cyl[None, :, 1] - p[:, 1:2]
        u, v = dx * c + dy * s, -dx * s + dy * c
        gap = np.hypot(u - np.clip(u, -a, a), v - np.clip(v, -b, b))
        hit |= (gap <= cyl[None, :, 2]).any(axis=1)
    x, y = p[:, :1], p[:, 1:2]
    indoors = ((x >= inside[:, 0]) & (x <= inside[:, 2]) & (y >= inside[:, 1]) & (y <= inside[:, 3])).any(axis=1)
    return (hit | ~indoors).reshape(np.shape(pose_xya)[:-1])


def footprint_collides_sampled(layout: Layout, pose_xya: np.ndarray, length: float, width: float,
                               step: float = 0.01) -> bool:
    """Reference for :func:`footprint_collides` at one pose: any point of a ``step`` grid over the
    rectangle (edges included) that is not free floor (``Layout.is_free``)."""
    p = np.asarray(pose_xya, np.float64)
    u = np.linspace(-length / 2, length / 2, max(2, math.ceil(length / step) + 1))
    v = np.linspace(-width / 2, width / 2, max(2, math.ceil(width / step) + 1))
    uu, vv = (g.ravel() for g in np.meshgrid(u, v, indexing="ij"))
    c, s = math.cos(p[2]), math.sin(p[2])
    pts = np.stack([p[0] + c * uu - s * vv, p[1] + s * uu + c * vv], axis=1)
    return bool((~layout.is_free(pts, 0.0)).any())


# --------------------------------------------------------------------------- the robot


@dataclass
class StepResult:
    """One motion: whether it ended in a collision, and the wheel odometry ``(dx, dy, dalpha)`` [3]
    (body frame of the pose before it)."""

    collided: bool
    odometry_delta: np.ndarray


class SimRobot:
    """A Jackal-like robot with a Kinect-like camera in ``scene``; every random draw from ``seed``.

    ``pose``: the true planar pose [3]; ``odometry_pose``: the wheel odometry integrated from the
    reset pose [3]; ``K`` [3, 3] and ``size`` (W, H) of the rendered images; ``tilt``: the mount.
    """

    def __init__(self, scene: Scene, cfg: NavigationConfig, seed: int, focal: float = 128.0, crop: int = 2):
        self.scene, self.cfg, self.seed = scene, cfg, int(seed)
        self.camera = kinect_camera(cfg, focal, crop)
        self.K, self.size = self.camera.K, self.camera.size
        self.tilt = CameraTilt(height=cfg.robot.camera_height, pitch=math.radians(cfg.robot.camera_pitch_deg), roll=0.0)
        streams = [np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(k,))) for k in range(3)]
        self._actuation, self._odometry, self._depth = streams
        self.pose: np.ndarray | None = None
        self.odometry_pose: np.ndarray | None = None
        self.collided = False
        self.steps = 0
        self.blocking = scene.layout.below(cfg.robot.robot_height)
        """The layout as the robot meets it: obstacles it drives under (underside above ``robot_height``) left out."""

    # state ---------------------------------------------------------------------------
    def collides(self, pose_xya: np.ndarray) -> np.ndarray:
        """[...] whether the footprint at ``pose_xya`` [..., 3] hits a wall or an obstacle lower than the robot."""
        return footprint_collides(self.blocking, pose_xya, self.cfg.robot.robot_length, self.cfg.robot.robot_width)

    def reset(self, pose_xya) -> None:
        """Place the robot at ``pose_xya`` (x, y, alpha); ValueError if its footprint collides there."""
        pose = np.asarray(pose_xya, np.float64).reshape(3).copy()
        pose[2] = float(wrap_angle(pose[2]))
        if bool(self.collides(pose)):
            raise ValueError(f"reset pose {np.round(pose, 3).tolist()} collides in {self.scene.kind} "
                             f"scene {self.scene.seed}")
        self.pose, self.odometry_pose = pose, pose.copy()
        self.collided, self.steps = False, 0

    @property
    def T_wc(self) -> np.ndarray:
        """Camera-to-world [4, 4] of the true pose."""
        self._check_reset()
        return camera_pose(self.pose, self.tilt)

    def _check_reset(self) -> None:
        if self.pose is None:
            raise RuntimeError("SimRobot: call reset(pose) first")

    # sensing -------------------------------------------------------------------------
    def render(self, pose_xya, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """RGB uint8 [H, W, 3] and depth float32 metres [H, W] at ``pose_xya``; Kinect noise drawn from
        ``rng`` (None: noise-free depth, still limited to the sensor's range)."""
        rgb, depth = self.scene.render(camera_pose(pose_xya, self.tilt), self.K, *self.size)
        if rng is not None:
            return rgb, kinect_depth(depth, self.cfg, rng)
        depth = depth.copy()
        depth[(depth < self.cfg.sim.depth_min_m) | (depth > self.cfg.sim.depth_max_m)] = 0
        return rgb, depth

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The current view: RGB uint8 [H, W, 3] and Kinect-like depth float32 metres [H, W] (0 = invalid)."""
        self._check_reset()
        return self.render(self.pose, self._depth)

    def goal_image(self, landmark: Landmark | str) -> tuple[np.ndarray, np.ndarray]:
        """The goal image taken at a landmark (or its name): RGB [H, W, 3], depth [H, W]; its depth noise
        comes from the robot's seed and the landmark's name only (the same for every robot built with this
        seed; ``navigate`` seeds each episode, so each episode's goal photo has its own noise)."""
        m = landmark if isinstance(landmark, Landmark) else self.scene.landmark(landmark)
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(3, zlib.crc32(m.name.encode()))))
        return self.render(m.pose, rng)

    # motion --------------------------------------------------------------------------
    def step(self, action: Action) -> StepResult:
        """Execute ``action``: FORWARD ``cfg.robot.forward_m``, LEFT / RIGHT ``cfg.robot.turn_deg``, STOP nothing;
        actuation noise of std ``cfg.sim.actuation_noise_xy`` (forward steps) and ``actuation_noise_yaw_deg``
        (every move).  After a collision the episode is over (RuntimeError on the next step)."""
        action = Action(action)
        if action == Action.STOP:
            self._check_reset()
            self.steps += 1
            return StepResult(False, np.zeros(3))
        cfg, rng = self.cfg, self._actuation
        turn = math.radians(cfg.robot.turn_deg)
        delta = {Action.FORWARD: (cfg.robot.forward_m, 0.0, 0.0), Action.LEFT: (0.0, 0.0, turn),
                 Action.RIGHT: (0.0, 0.0, -turn)}[action]
        delta = np.array(delta)
        if action == Action.FORWARD:
            delta[:2] += rng.normal(0.0, cfg.sim.actuation_noise_xy, 2)
        delta[2] += rng.normal(0.0, math.radians(cfg.sim.actuation_noise_yaw_deg))
        return self.move(delta)

    def move(self, delta) -> StepResult:
        """Move by the body-frame ``delta`` (dx, dy, dalpha) exactly (a driven, noise-free command),
        swept for collisions; the robot stops at the last free pose of the sweep when it hits something."""
        self._check_reset()
        if self.collided:
            raise RuntimeError("SimRobot: the robot collided; the episode is over (reset it)")
        delta = np.asarray(delta, np.float64).reshape(3)
        n = max(1, math.ceil(max(np.hypot(delta[0], delta[1]) / _SWEEP_M, abs(delta[2]) / _SWEEP_RAD)))
        sweep = apply_delta(self.pose, delta[None] * (np.arange(1, n + 1) / n)[:, None])  # [n, 3]
        bad = np.flatnonzero(self.collides(sweep))
        new = sweep[-1] if not len(bad) else (sweep[bad[0] - 1] if bad[0] else self.pose)
        moved = body_delta(self.pose, new)
        self.pose = new
        self.collided = bool(len(bad))
        self.steps += 1
        odo = self.odometry(moved)
        self.odometry_pose = apply_delta(self.odometry_pose, odo)
        return StepResult(self.collided, odo)

    def odometry(self, moved: np.ndarray) -> np.ndarray:
        """Wheel odometry [3] of a true body-frame motion ``moved`` [3]: travel and turn scaled by
        ``1 + N(0, cfg.sim.odometry_drift)`` each (two draws from the odometry stream)."""
        e = self._odometry.normal(0.0, self.cfg.sim.odometry_drift, 2)
        return np.array([moved[0] * (1 + e[0]), moved[1] * (1 + e[0]), moved[2] * (1 + e[1])])
