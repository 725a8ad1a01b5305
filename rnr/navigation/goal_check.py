"""Checking goal-pose hypotheses against the occupancy map (an addition to the paper's RNR-Nav).

The paper takes the target pose as the correlation heatmap's peak.  On our maps that peak is often metres
off for a single goal image, while a pose near the truth is usually among the heatmap's first few dozen
modes.  The goal image's depth tells them apart: seen from the right pose, its points in the robot's
obstacle band land on the occupancy map's obstacles and its floor points on free cells.

``check_goal``:

1. **Candidates**: the ``k`` largest entries of the heatmap ``log_prob`` [R, U, V], each suppressing its
   neighbours within ``radius_cells`` cells and ``radius_bins`` yaw bins (non-maximum suppression).
2. **Scan**: the goal depth's points nearer than ``occupancy_max_depth_m``, classified by height with the
   rule of :func:`rnr.navigation.occupancy.classify_depth` (floor / obstacle band), in the robot's body frame, evenly
   thinned to at most ``goal_scan_points`` of each class.
3. **Likelihood field** (as in laser Monte Carlo localization): an obstacle point ``d`` metres from the
   nearest occupied cell centre has ``p = z_hit exp(-d^2 / 2 sigma^2) + z_rand``; a floor point has
   ``z_hit + z_rand`` on a free cell, ``z_rand`` elsewhere; points off the grid ``z_rand``.  The scan's
   log-likelihood is ``sum log p / kappa`` (``kappa`` > 1: neighbouring pixels are not independent).
   With ``goal_yaw_sweep`` each candidate's cell is also tried at every heatmap yaw bin, and the bin its
   depth fits best (heatmap log-probability + scan log-likelihood) joins the candidates (:func:`yaw_sweep`).
   With ``goal_search`` the candidates also include the best poses of an exhaustive search that does not
   look at the heatmap (:func:`scan_search`): the scan's likelihood at every free cell of a
   ``goal_search_stride_m`` grid and ``goal_search_yaw_bins`` yaws, non-maximum suppressed.  A goal image
   with little valid depth in range (Laboratory plant_pillar looks across the room: a pillar and a shelf)
   gives a heatmap with no mode near the truth among its first hundreds, yet the search finds the place;
   such a candidate's heatmap term is the entry under it (:func:`heatmap_log_prob_at`).
4. **Refinement**: each candidate moves to the best of a 5 x 5 x 5 grid of offsets (±``refine_m``,
   ±``refine_deg``), then again at 0.4 x that spacing.
5. **Choice**: the candidate with the highest ``log_prob + log-likelihood`` (+ the keyframes' photometric
   term, :mod:`rnr.navigation.keyframes`); its **inlier share** (obstacle
   points within 2 sigma of an obstacle, floor points on free cells) and its **margin** (how many nats it
   beats the best candidate farther than ``goal_margin_m`` from it by) are what a navigator can refuse a
   goal by: a goal that fits nowhere, or equally well in two places (a symmetric corridor).

The same likelihood field also weighs the particle filter's particles while the robot drives
(:class:`ParticleScanLikelihood`, ``navigation.track_scan_*``): each frame's depth adds its scan
log-likelihood to the heatmap's, as a laser adds its term in AMCL.

``scan_log_likelihood_reference`` is the plain per-pose, per-point loop the vectorised
``LikelihoodField.log_likelihood`` is tested against.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from rnr.config import NavigationConfig
from rnr.localization.heatmap import Heatmap
from rnr.localization.pose import CameraTilt, pose_matrix, wrap_angle
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap, classify_depth

Z_HIT, Z_RAND = 0.9, 0.1
_REFINE_SCALES = (1.0, 0.4)
_SEARCH_CHUNK = 8192
"""Poses scored at a time by :func:`scan_search` (bounds its [poses, points] arrays)."""
_SEARCH_SHORTLIST = 50
""":func:`scan_search` runs its non-maximum suppression over this many x ``goal_search_modes`` best poses."""


@dataclass
class Scan:
    """The goal image's classified points in the robot's body frame: ``obstacle`` [P, 2], ``floor`` [F, 2] (m)."""

    obstacle: np.ndarray
    floor: np.ndarray

    def __len__(self) -> int:
        return len(self.obstacle) + len(self.floor)


def _thin(points: np.ndarray, at_most: int) -> np.ndarray:
    if len(points) <= at_most:
        return points
    return points[np.linspace(0, len(points) - 1, at_most).round().astype(np.int64)]


def scan_from_depth(depth: np.ndarray, K: np.ndarray, tilt: CameraTilt, cfg: NavigationConfig) -> Scan:
    """Body-frame floor and obstacle points of ``depth`` [H, W] metres (0 / non-finite invalid), intrinsics
    ``K`` [3, 3], camera mount ``tilt`` (height above the floor, pitch, roll)."""
    floor, obstacle = classify_depth(depth, K, pose_matrix(np.zeros(3), tilt), cfg)
    return Scan(_thin(obstacle, cfg.goal_check.goal_scan_points), _thin(floor, cfg.goal_check.goal_scan_points))


class LikelihoodField:
    """Per-point likelihoods of body-frame scans at planar poses on an :class:`OccupancyMap`."""

    def __init__(self, occupancy: OccupancyMap, sigma_m: float, kappa: float):
        if not (sigma_m > 0 and kappa > 0):
            raise ValueError(f"LikelihoodField: sigma_m and kappa must be > 0, got {sigma_m}, {kappa}")
        self.occupancy, self.sigma, self.kappa = occupancy, float(sigma_m), float(kappa)
        occupied = occupancy.state == OCCUPIED
        if occupied.any():
            self.distance = ndimage.distance_transform_edt(~occupied) * occupancy.resolution
        else:
            self.distance = np.full(occupancy.shape, np.inf)
        """[U, V] metres from each cell centre to the nearest occupied cell centre."""
        self.free = occupancy.state == FREE
        self._p_obstacle = Z_HIT * np.exp(-0.5 * (self.distance / self.sigma) ** 2) + Z_RAND  # [U, V]
        self._p_floor = np.where(self.free, Z_HIT + Z_RAND, Z_RAND)  # [U, V]
        """p of an obstacle / floor point in each cell of the grid (a point off the grid has ``Z_RAND``)."""
        self._log_obstacle, self._log_floor = np.log(self._p_obstacle), np.log(self._p_floor)
        # the log tables with a border of log Z_RAND: a point off the grid is clipped onto the border, so one gather
        # gives what the inside test and np.where give (the sums are the same numbers in the same order)
        border = math.log(Z_RAND)
        self._padded_obstacle = np.pad(self._log_obstacle, 1, constant_values=border).ravel()
        self._padded_floor = np.pad(self._log_floor, 1, constant_values=border).ravel()

    def _cells(self, poses: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World cells of body points ``pts`` [P, 2] at ``poses`` [N, 3] -> (u, v clipped [N, P], inside [N, P])."""
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        wx = poses[:, :1] + c * pts[None, :, 0] - s * pts[None, :, 1]
        wy = poses[:, 1:2] + s * pts[None, :, 0] + c * pts[None, :, 1]
        occ = self.occupancy
        (x0, y0), res, (U, V) = occ.origin_xy, occ.resolution, occ.shape
        u = np.floor((wx - x0) / res)  # eq. 1 as rnr.geometry.point_to_cell, one coordinate at a time
        v = np.floor((wy - y0) / res)
        inside = (u >= 0) & (u < U) & (v >= 0) & (v < V)
        return np.clip(u, 0, U - 1).astype(np.intp), np.clip(v, 0, V - 1).astype(np.intp), inside

    def _padded_index(self, poses: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Flat indices [N, P] into the border-padded tables of body points ``pts`` [P, 2] at ``poses`` [N, 3]."""
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        wx = poses[:, :1] + c * pts[None, :, 0] - s * pts[None, :, 1]
        wy = poses[:, 1:2] + s * pts[None, :, 0] + c * pts[None, :, 1]
        occ = self.occupancy
        (x0, y0), res, (U, V) = occ.origin_xy, occ.resolution, occ.shape
        u = np.clip(np.floor((wx - x0) / res), -1, U).astype(np.intp) + 1  # eq. 1, the border row/column off it
        v = np.clip(np.floor((wy - y0) / res), -1, V).astype(np.intp) + 1
        return u * (V + 2) + v

    def point_probabilities(self, poses: np.ndarray, scan: Scan) -> tuple[np.ndarray, np.ndarray]:
        """(obstacle p [N, P], floor p [N, F]) of ``scan`` at ``poses`` [N, 3]."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        u, v, inside = self._cells(poses, scan.obstacle)
        p_obs = np.where(inside, self._p_obstacle[u, v], Z_RAND)
        u, v, inside = self._cells(poses, scan.floor)
        return p_obs, np.where(inside, self._p_floor[u, v], Z_RAND)

    def log_likelihood(self, poses: np.ndarray, scan: Scan) -> np.ndarray:
        """[N] ``sum log p / kappa`` of ``scan`` at each of ``poses`` [N, 3]."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        total = np.take(self._padded_obstacle, self._padded_index(poses, scan.obstacle)).sum(1)
        return (total + np.take(self._padded_floor, self._padded_index(poses, scan.floor)).sum(1)) / self.kappa

    def inlier_share(self, pose: np.ndarray, scan: Scan) -> float:
        """Share of ``scan``'s points that fit at ``pose`` [3]: obstacle points within 2 sigma of an obstacle,
        floor points on free cells (NaN for an empty scan)."""
        if len(scan) == 0:
            return math.nan
        p_obs, p_floor = self.point_probabilities(np.asarray(pose)[None], scan)
        hit = Z_HIT * math.exp(-2.0) + Z_RAND
        return float(((p_obs >= hit).sum() + (p_floor > Z_RAND).sum()) / len(scan))


def scan_log_likelihood_reference(field: LikelihoodField, poses: np.ndarray, scan: Scan) -> np.ndarray:
    """The plain loop over poses and points that :meth:`LikelihoodField.log_likelihood` vectorises."""
    occ = field.occupancy
    out = []
    for x, y, a in np.asarray(poses, dtype=np.float64).reshape(-1, 3):
        total = 0.0
        for kind, pts in (("obstacle", scan.obstacle), ("floor", scan.floor)):
            for bx, by in pts:
                wx, wy = x + math.cos(a) * bx - math.sin(a) * by, y + math.sin(a) * bx + math.cos(a) * by
                u = math.floor((wx - occ.origin_xy[0]) / occ.resolution)
                v = math.floor((wy - occ.origin_xy[1]) / occ.resolution)
                if not (0 <= u < occ.shape[0] and 0 <= v < occ.shape[1]):
                    p = Z_RAND
                elif kind == "obstacle":
                    p = Z_HIT * math.exp(-0.5 * (field.distance[u, v] / field.sigma) ** 2) + Z_RAND
                else:
                    p = Z_HIT + Z_RAND if occ.state[u, v] == FREE else Z_RAND
                total += math.log(p)
        out.append(total / field.kappa)
    return np.array(out)


def heatmap_candidates(hm: Heatmap, k: int, radius_cells: int = 2, radius_bins: int = 1
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` strongest modes of ``hm`` by greedy non-maximum suppression -> (xya [k', 3] at cell centres
    and bin angles, log_prob [k']), strongest first; fewer than ``k`` when the finite entries run out."""
    lp = hm.log_prob.detach().double().clone().numpy()
    R, U, V = lp.shape
    x0, y0 = hm.origin_xy
    poses, scores = [], []
    for _ in range(k):
        i = int(np.argmax(lp))
        best = lp.flat[i]
        if not np.isfinite(best):
            break
        r, u, v = np.unravel_index(i, lp.shape)
        poses.append((x0 + (u + 0.5) * hm.cell_size, y0 + (v + 0.5) * hm.cell_size, 2 * math.pi * r / R))
        scores.append(best)
        bins = [(r + d) % R for d in range(-radius_bins, radius_bins + 1)]
        lp[np.ix_(bins, range(max(0, u - radius_cells), min(U, u + radius_cells + 1)),
                  range(max(0, v - radius_cells), min(V, v + radius_cells + 1)))] = -np.inf
    return np.array(poses, dtype=np.float64).reshape(-1, 3), np.array(scores, dtype=np.float64)


def yaw_sweep(hm: Heatmap, field: LikelihoodField, scan: Scan, poses: np.ndarray, log_prob: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """``poses`` [k, 3] and ``log_prob`` [k] plus, for each candidate's cell, its best heatmap yaw bin by
    ``log_prob[r, u, v]`` + scan log-likelihood over all R bins, when that bin is not the candidate's own
    -> (poses [k', 3], log_prob [k']) with k <= k' <= 2k, the originals first.

    The heatmap places a single goal image's cell far better than its yaw (Laboratory plant_pillar: the
    peak 0.26 m from the truth at -71 deg, no candidate of that cell within 50 deg), and the scan and the
    keyframes tell yaws apart sharply (10 deg off: photometric share 0.97 -> 0.25-0.38), so each cell is
    also tried at the yaw its depth fits best."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    if len(poses) == 0:
        return poses, np.asarray(log_prob, dtype=np.float64)
    lp = hm.log_prob.detach().double().numpy()
    R = lp.shape[0]
    own, u, v = _heatmap_entry(hm, poses)
    yaws = 2 * math.pi * np.arange(R) / R
    sweep = np.repeat(poses[:, None, :], R, axis=1)  # [k, R, 3]
    sweep[:, :, 2] = yaws[None]
    total = lp[:, u, v].T + field.log_likelihood(sweep.reshape(-1, 3), scan).reshape(len(poses), R)  # [k, R]
    total = np.where(np.isfinite(total), total, -np.inf)
    best = total.argmax(1)
    new = (best != own) & np.isfinite(total[np.arange(len(poses)), best])
    extra = sweep[np.arange(len(poses)), best][new]
    return np.concatenate([poses, extra]), np.concatenate([np.asarray(log_prob, dtype=np.float64),
                                                           lp[best[new], u[new], v[new]]])


def _heatmap_entry(hm: Heatmap, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nearest yaw bin r, cell u, cell v) [k] int64 of the heatmap entry under each pose [k, 3] (u, v may lie
    off the map)."""
    x0, y0 = hm.origin_xy
    u = np.floor((poses[:, 0] - x0) / hm.cell_size).astype(np.int64)
    v = np.floor((poses[:, 1] - y0) / hm.cell_size).astype(np.int64)
    r = np.round(np.mod(poses[:, 2], 2 * math.pi) / (2 * math.pi / hm.R)).astype(np.int64) % hm.R
    return r, u, v


def search_grid(field: LikelihoodField, stride_m: float, yaw_bins: int) -> np.ndarray:
    """The poses [M, 3] of the exhaustive scan search: the centre cell of every ``stride_m`` block of the
    occupancy grid that is free, at ``yaw_bins`` yaws ``2 pi b / yaw_bins``."""
    occ = field.occupancy
    s = max(1, int(round(stride_m / occ.resolution)))
    off = s // 2
    uv = np.argwhere(field.free[off::s, off::s]) * s + off  # [C, 2]
    xy = occ.cell_to_world(uv)
    yaws = 2 * math.pi * np.arange(yaw_bins) / yaw_bins
    return np.concatenate([np.repeat(xy, yaw_bins, axis=0), np.tile(yaws, len(xy))[:, None]], axis=1)


def pose_nms(poses: np.ndarray, scores: np.ndarray, k: int, radius_m: float, radius_deg: float) -> np.ndarray:
    """Indices [k'] (k' <= k) of greedy non-maximum suppression: the best-scoring pose of ``poses`` [M, 3]
    (``scores`` [M], non-finite never chosen) is kept and suppresses every pose within ``radius_m`` and
    ``radius_deg`` (circular yaw) of it, then the best of the rest, and so on."""
    alive = np.isfinite(scores)
    order = np.argsort(-np.where(alive, scores, -np.inf), kind="stable")
    keep: list[int] = []
    yaw_tol = math.radians(radius_deg)
    for i in order:
        if len(keep) >= k:
            break
        if not alive[i]:
            continue
        keep.append(int(i))
        near = (np.hypot(poses[:, 0] - poses[i, 0], poses[:, 1] - poses[i, 1]) < radius_m) & \
            (np.abs(wrap_angle(poses[:, 2] - poses[i, 2])) < yaw_tol)
        alive &= ~near
    return np.array(keep, dtype=np.int64)


def scan_search(field: LikelihoodField, scan: Scan, cfg: NavigationConfig) -> tuple[np.ndarray, np.ndarray]:
    """Goal candidates that do not come from the heatmap: the scan (thinned to ``goal_search_points`` per
    class) scored on every pose of :func:`search_grid` (``goal_search_stride_m``, ``goal_search_yaw_bins``),
    and the ``goal_search_modes`` best after :func:`pose_nms` (radius two grid strides and two yaw bins)
    -> (xya [k, 3], scan log-likelihood [k] of the thinned scan)."""
    grid = search_grid(field, cfg.goal_check.goal_search_stride_m, cfg.goal_check.goal_search_yaw_bins)
    if len(grid) == 0 or len(scan) == 0:
        return np.zeros((0, 3)), np.zeros(0)
    points = cfg.goal_check.goal_search_points
    thin = Scan(_thin(scan.obstacle, points), _thin(scan.floor, points))
    ll = np.concatenate([field.log_likelihood(grid[i:i + _SEARCH_CHUNK], thin)
                         for i in range(0, len(grid), _SEARCH_CHUNK)])
    top = np.argsort(-ll, kind="stable")[:_SEARCH_SHORTLIST * cfg.goal_check.goal_search_modes]  # NMS: the best only
    keep = top[pose_nms(grid[top], ll[top], cfg.goal_check.goal_search_modes, 2 * cfg.goal_check.goal_search_stride_m,
                        2 * 360.0 / cfg.goal_check.goal_search_yaw_bins)]
    return grid[keep], ll[keep]


def heatmap_log_prob_at(hm: Heatmap, poses: np.ndarray) -> np.ndarray:
    """log H [k] of the entry (cell, nearest yaw bin) under each pose [k, 3]; off the map, unobserved or NaN
    entries give the heatmap's smallest finite value (a candidate the heatmap does not support)."""
    lp = hm.log_prob.detach().double().numpy()
    _, U, V = lp.shape
    finite = lp[np.isfinite(lp)]
    low = float(finite.min()) if finite.size else -math.inf
    r, u, v = _heatmap_entry(hm, np.asarray(poses, dtype=np.float64).reshape(-1, 3))
    inside = (u >= 0) & (u < U) & (v >= 0) & (v < V)
    val = np.full(len(r), low)
    val[inside] = lp[r[inside], u[inside], v[inside]]
    return np.where(np.isfinite(val), val, low)


def refine_poses(field: LikelihoodField, scan: Scan, poses: np.ndarray, step_m: float, step_deg: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Coarse-to-fine grid search of each pose [N, 3] within ±``step_m`` and ±``step_deg`` (5 x 5 x 5 offsets,
    then again at 0.4 x) -> (refined poses [N, 3], their log-likelihoods [N])."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    grid = np.linspace(-1.0, 1.0, 5)
    offsets = np.stack(np.meshgrid(grid * step_m, grid * step_m, grid * math.radians(step_deg), indexing="ij"),
                       -1).reshape(-1, 3)
    best = poses.copy()
    ll = field.log_likelihood(best, scan)
    for scale in _REFINE_SCALES:
        trial = (best[:, None] + scale * offsets[None]).reshape(-1, 3)
        trial_ll = field.log_likelihood(trial, scan).reshape(len(best), -1)
        k = trial_ll.argmax(1)
        better = trial_ll[np.arange(len(best)), k] > ll
        best[better] = trial.reshape(len(best), -1, 3)[better, k[better]]
        ll[better] = trial_ll[better, k[better]]
    best[:, 2] = wrap_angle(best[:, 2])
    return best, ll


@dataclass
class GoalCheck:
    """The checked goal: ``xya`` [3], its ``inliers`` share and ``margin`` (nats over the best candidate farther
    than ``goal_margin_m``; inf when there is none), the ``candidates`` [k, 3] (refined), their heatmap
    ``log_prob`` [k] and scan ``log_likelihood`` [k], and the ``chosen`` index (0 = the heatmap's peak)."""

    xya: np.ndarray
    inliers: float
    margin: float
    candidates: np.ndarray
    log_prob: np.ndarray
    log_likelihood: np.ndarray
    chosen: int
    photo: np.ndarray | None = None
    """[k] the candidates' photometric shares (:mod:`rnr.navigation.keyframes`), None without that check."""

    @property
    def photo_share(self) -> float:
        """The chosen pose's photometric share (nan without the keyframe check)."""
        return math.nan if self.photo is None else float(self.photo[self.chosen])


def check_goal(hm: Heatmap, field: LikelihoodField, scan: Scan, cfg: NavigationConfig,
               appearance: Callable[[np.ndarray], np.ndarray] | None = None, prune_photo: bool = True) -> GoalCheck:
    """The goal pose: the heatmap candidate (refined) with the best heatmap log-probability + scan log-likelihood
    (+ ``cfg.goal_check.goal_photo_nats`` x its photometric share, when ``appearance(poses [k, 3]) -> shares [k]``
    is given: of the candidates that can decide, :func:`photo_shares_needed`, or with ``prune_photo`` false of
    every candidate, :func:`photo_shares_all`; the same pose and margin either way)."""
    poses, log_prob = heatmap_candidates(hm, cfg.goal_check.goal_candidates)
    if len(poses) == 0:
        raise ValueError("check_goal: the heatmap has no finite entry")
    if cfg.goal_check.goal_yaw_sweep:
        poses, log_prob = yaw_sweep(hm, field, scan, poses, log_prob)
    if cfg.goal_check.goal_search:
        found, _ = scan_search(field, scan, cfg)
        poses = np.concatenate([poses, found])
        log_prob = np.concatenate([log_prob, heatmap_log_prob_at(hm, found)])
    refined, ll = refine_poses(field, scan, poses, cfg.goal_check.goal_refine_m, cfg.goal_check.goal_refine_deg)
    total = log_prob + ll
    photo = None
    if appearance is not None:
        photo = (photo_shares_needed(refined, total, cfg.goal_check.goal_photo_nats, cfg.goal_check.goal_margin_m,
                                     appearance) if prune_photo else photo_shares_all(refined, appearance))
        total = np.where(np.isnan(photo), -np.inf, total + cfg.goal_check.goal_photo_nats * np.nan_to_num(photo))
    j = int(np.argmax(total))
    far = np.hypot(*(refined[:, :2] - refined[j, :2]).T) > cfg.goal_check.goal_margin_m
    margin = float(total[j] - total[far].max()) if far.any() else math.inf
    return GoalCheck(refined[j], field.inlier_share(refined[j], scan), margin, refined, log_prob, ll, j, photo)


_PHOTO_BATCH = 4
"""Candidates whose photometric share :func:`photo_shares_needed` asks for at a time."""


def photo_shares_needed(poses: np.ndarray, base: np.ndarray, nats: float, margin_m: float,
                        appearance: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """The photometric shares [k] of the candidates ``poses`` [k, 3] that can decide :func:`check_goal`'s choice or
    its margin, NaN for the others (exactly the choice and margin of scoring them all).

    A candidate's total is ``base`` + ``nats`` x share with the share in [0, 1], so it is at most ``base + nats``:
    candidates are scored in descending ``base`` until the next one's bound falls below the best total found (it
    cannot be chosen), then the candidates farther than ``margin_m`` from the chosen one likewise until their bound
    falls to the best far total (the margin's other end).  The shares cost a projection into every keyframe per
    candidate, most of the goal check's time when all are scored."""
    k = len(poses)
    shares = np.full(k, np.nan)
    if k == 0:
        return shares
    order = np.argsort(-base, kind="stable")

    def score(idx: np.ndarray) -> None:
        shares[idx] = np.asarray(appearance(poses[idx]), dtype=np.float64).reshape(len(idx))

    def totals() -> np.ndarray:
        return np.where(np.isnan(shares), -np.inf, base + nats * np.nan_to_num(shares))

    def fill(candidates: np.ndarray, best_of) -> None:
        """Score ``candidates`` (in descending base) while the next one's bound reaches ``best_of()``."""
        todo = [i for i in candidates if np.isnan(shares[i])]
        while todo:
            if not base[todo[0]] + nats >= best_of():
                return
            score(np.array(todo[:_PHOTO_BATCH]))
            todo = todo[_PHOTO_BATCH:]

    fill(order, lambda: totals().max())
    j = int(np.argmax(totals()))
    far = np.hypot(*(poses[:, :2] - poses[j, :2]).T) > margin_m
    fill(order[far[order]], lambda: totals()[far].max() if far.any() else np.inf)
    return shares


def photo_shares_all(poses: np.ndarray, appearance: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """The plain reference of :func:`photo_shares_needed`: every candidate's share [k]."""
    return np.asarray(appearance(poses), dtype=np.float64).reshape(len(poses))


class ParticleScanLikelihood:
    """``extra_likelihood(depth, tilt)`` for :class:`~rnr.localization.localizer.CorrelationLocalizer`: the
    frame's scan (at most ``track_scan_points`` per class) on the occupancy map's likelihood field (std
    ``goal_scan_sigma_m``, divided by ``track_scan_kappa``), as a function of the particles [N, 3]."""

    def __init__(self, occupancy: OccupancyMap, K: np.ndarray, cfg: NavigationConfig):
        self.field = LikelihoodField(occupancy, cfg.goal_check.goal_scan_sigma_m, cfg.goal_check.track_scan_kappa)
        self.K = np.asarray(K, dtype=np.float64)
        self.cfg = replace(cfg, goal_check=replace(cfg.goal_check, goal_scan_points=cfg.goal_check.track_scan_points))

    def __call__(self, depth: np.ndarray, tilt: CameraTilt):
        scan = scan_from_depth(depth, self.K, tilt, self.cfg)
        if len(scan) == 0:
            return None
        return lambda particles: self.field.log_likelihood(np.asarray(particles, dtype=np.float64), scan)
