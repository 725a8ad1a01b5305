"""The embedded synthetic scenes: geometry of the rendered depth, free-space trajectories, the depth
noise model, determinism and the ScanNet export layout they are written in."""

from __future__ import annotations

import dataclasses
import json
import math

import cv2
import numpy as np
import pytest

from rnr.config import SyntheticConfig
from rnr.data.scannet import open_scene
from rnr.data.synthetic import (
    apply_depth_noise,
    generate_scene,
    intrinsics_matrix,
    make_scene,
    make_trajectory,
    poses_from_angles,
)
from rnr.data.synthetic_geometry import DOOR_H, DOOR_W, Door, Layout, Obstacle, Room

SMALL = SyntheticConfig(width=160, height=120, fx=144.4, fy=144.4, cx=79.7, cy=60.7, frames_per_scene=20)


def _backproject(depth: np.ndarray, K: np.ndarray, T: np.ndarray) -> np.ndarray:
    """World points [M, 3] of the valid pixels of z-depth ``depth`` [H, W]."""
    v, u = np.nonzero(depth > 0)
    z = depth[v, u].astype(np.float64)
    cam = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
    return cam @ T[:3, :3].T + T[:3, 3]


def _box_sdf(p: np.ndarray, lo, hi) -> np.ndarray:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    q = np.abs(p - (lo + hi) / 2) - (hi - lo) / 2
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def _cylinder_sdf(p: np.ndarray, centre, r: float, z0: float, z1: float) -> np.ndarray:
    a = np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1]) - r
    b = np.abs(p[:, 2] - (z0 + z1) / 2) - (z1 - z0) / 2
    return np.minimum(np.maximum(a, b), 0) + np.hypot(np.maximum(a, 0), np.maximum(b, 0))


def _obstacle_sdf(p: np.ndarray, o: Obstacle) -> np.ndarray:
    if o.kind == "cylinder":
        return _cylinder_sdf(p, o.centre, o.radius, o.lo[2], o.hi[2])
    return _box_sdf(p, o.lo, o.hi)


def _solid_distance(p: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Distance [M] from points to the nearest wall or obstacle surface, and the most negative signed
    distance [M] (how deep a point lies inside one)."""
    near, inside = np.full(len(p), np.inf), np.full(len(p), np.inf)
    for s in [_box_sdf(p, lo, hi) for lo, hi, _ in layout.walls] + [_obstacle_sdf(p, o) for o in layout.obstacles]:
        near = np.minimum(near, np.abs(s))
        inside = np.minimum(inside, s)
    return near, inside


def _level_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    return poses_from_angles(np.array([[x, y, z]]), np.array([yaw]), np.zeros(1), np.zeros(1))[0]


@pytest.fixture(scope="module")
def base_scene():
    return make_scene(dataclasses.replace(SMALL, max_rooms=1), seed=4)


def _one_room(base, obstacles=()):
    """A 5 m x 4 m room without doors, 2.6 m high, with the materials of ``base``."""
    r = base.layout.rooms[0]
    room = Room(0.0, 0.0, 5.0, 4.0, r.wall_mat, r.floor_mat, r.ceiling_mat)
    return dataclasses.replace(base, layout=Layout([room], [], list(obstacles), 2.6))


def test_depth_of_a_known_wall_floor_box_and_cylinder(base_scene):
    K = intrinsics_matrix(SMALL)
    w, h = SMALL.width, SMALL.height
    T = _level_pose(1.0, 2.0, 1.3, 0.0)  # looking along +x at the wall x = 4.95 (inside of x = 5 +- 0.05)
    _, depth = _one_room(base_scene).render(T, K, w, h)
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    ray = np.stack([np.ones_like(u, float), -(u - K[0, 2]) / K[0, 0], -(v - K[1, 2]) / K[1, 1]], axis=-1)
    # analytic exit of the z-depth-parameterised rays from the room's inside (0.05..4.95, 0.05..3.95, 0..2.6)
    o = np.array([1.0, 2.0, 1.3])
    lo, hi = np.array([0.05, 0.05, 0.0]), np.array([4.95, 3.95, 2.6])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ray > 0, (hi - o) / ray, (lo - o) / ray)
    expected = np.nanmin(np.where(ray != 0, t, np.inf), axis=-1)
    np.testing.assert_allclose(depth, expected, atol=2e-4)
    wall = np.abs(ray[..., 0] * depth + o[0] - 4.95) < 1e-4
    assert wall.mean() > 0.3 and np.allclose(depth[wall], 3.95, atol=2e-4)  # a plane facing the camera
    bottom = depth[int(K[1, 2]) + 50:, int(K[0, 2]) - 40:int(K[0, 2]) + 40]  # the floor, at z = h fy / (v - cy)
    rows = np.arange(int(K[1, 2]) + 50, h)[:, None] - K[1, 2]
    np.testing.assert_allclose(bottom, np.broadcast_to(1.3 * K[1, 1] / rows, bottom.shape), rtol=1e-4)

    m = base_scene.layout.rooms[0].wall_mat
    box = Obstacle("box", (3.5, 1.7, 0.0), (4.0, 2.3, 2.0), "cabinet", 0, (m,) * 7)
    cyl = Obstacle("cylinder", (2.6, 1.3, 0.0), (3.0, 1.7, 2.6), "pillar", 0, (m,) * 7)
    scene = _one_room(base_scene, [box, cyl])
    _, depth = scene.render(T, K, w, h)
    cu, cv = int(round(K[0, 2])), int(round(K[1, 2]))
    assert abs(depth[cv, cu] - 2.5) < 1e-4  # the box face x = 3.5
    # the pillar at (2.8, 1.5), r = 0.2, on the right of the image (world -y is image right)
    yaw_to = math.atan2(1.5 - 2.0, 2.8 - 1.0)
    u_pillar = int(round(K[0, 2] - math.tan(yaw_to) * K[0, 0]))
    hit = _backproject(np.where(np.arange(w) == u_pillar, depth, 0), K, T)
    assert np.abs(np.hypot(hit[:, 0] - 2.8, hit[:, 1] - 1.5) - 0.2).max() < 1e-3
    # the camera inside a wall or outside every room is an error
    with pytest.raises(ValueError, match="not inside"):
        scene.render(_level_pose(5.0, 2.0, 1.3, 0.0), K, w, h)


@pytest.mark.parametrize("x", [1.5, 3.95, 4.0, 4.03, 4.05, 4.4])
def test_views_through_a_door_from_the_room_the_opening_and_the_next_room(base_scene, x):
    """Two rooms side by side (x 0..4 and 4..8) with a door in x = 4; the camera walks through it."""
    r = base_scene.layout.rooms[0]
    rooms = [Room(0.0, 0.0, 4.0, 3.0, r.wall_mat, r.floor_mat, r.ceiling_mat),
             Room(4.0, 0.0, 8.0, 3.0, r.floor_mat, r.wall_mat, r.ceiling_mat)]
    layout = Layout(rooms, [Door((0, 1), 0, 4.0, 1.5, DOOR_W, DOOR_H)], [], 2.6)
    scene = dataclasses.replace(base_scene, layout=layout)
    K = intrinsics_matrix(SMALL)
    T = _level_pose(x, 1.5, 1.3, 0.0)
    _, depth = scene.render(T, K, SMALL.width, SMALL.height)
    cu, cv = int(round(K[0, 2])), int(round(K[1, 2]))
    assert abs(depth[cv, cu] - (7.95 - x)) < 1e-4  # the far wall of the next room, through the door
    p = _backproject(depth, K, T)
    solid, inside = _solid_distance(p, layout)
    near = np.minimum.reduce([solid, np.abs(p[:, 2]), np.abs(p[:, 2] - 2.6)])
    assert near.max() < 0.01 and inside.min() > -0.01
    back = _level_pose(x, 1.5, 1.3, math.pi)
    _, depth = scene.render(back, K, SMALL.width, SMALL.height)
    assert abs(depth[cv, cu] - (x - 0.05)) < 1e-4  # and back into the first room
    if 3.95 <= x <= 4.05:  # in the opening: 0.45 m from either jamb
        assert abs(scene.layout.clearance(np.array([x, 1.5])) - DOOR_W / 2) < 1e-9


def test_pictures_show_their_photograph_upright(base_scene):
    """A photograph on each of the 4 walls reads as the photograph (not mirrored or upside down)."""
    from skimage.data import astronaut

    r = base_scene.layout.rooms[0]
    room = Room(0.0, 0.0, 4.0, 4.0, r.wall_mat, r.floor_mat, r.ceiling_mat)
    mats, bank = base_scene.materials, base_scene.materials.bank
    tex, lo, hi = bank.index("astronaut"), 0.05, 3.95
    walls = {0: ((lo, 1.5), (lo + 0.02, 2.5), math.pi), 1: ((hi - 0.02, 1.5), (hi, 2.5), 0.0),
             2: ((1.5, lo), (2.5, lo + 0.02), -math.pi / 2), 3: ((1.5, hi - 0.02), (2.5, hi), math.pi / 2)}
    src = cv2.resize(cv2.cvtColor(astronaut(), cv2.COLOR_RGB2GRAY), (40, 40)).astype(float)
    K = intrinsics_matrix(SMALL)
    for side, (a, b, yaw) in walls.items():  # side: wall x = lo, x = hi, y = lo, y = hi; face code = side
        u0, u1 = (a[1], b[1]) if side < 2 else (a[0], b[0])
        photo = mats.picture(np.random.default_rng(0), tex, u0, u1, 1.0, 2.0, flip=side in (1, 2))
        face = [r.wall_mat] * 7
        face[side] = photo
        pic = Obstacle("box", (a[0], a[1], 1.0), (b[0], b[1], 2.0), "picture", 0, tuple(face))
        scene = dataclasses.replace(base_scene, layout=Layout([room], [], [pic], 2.6))
        rgb, depth = scene.render(_level_pose(2.0, 2.0, 1.5, yaw), K, SMALL.width, SMALL.height)
        v, u = np.nonzero(np.abs(depth - depth[int(K[1, 2]), int(K[0, 2])]) < 1e-3)
        crop = cv2.cvtColor(rgb[v.min():v.max() + 1, u.min():u.max() + 1], cv2.COLOR_RGB2GRAY)
        crop = cv2.resize(crop, (40, 40)).astype(float)
        assert np.corrcoef(crop.ravel(), src.ravel())[0, 1] > 0.9, side
        assert np.corrcoef(crop[:, ::-1].ravel(), src.ravel())[0, 1] < 0.5, side


@pytest.fixture(scope="module")
def furnished():
    cfg = dataclasses.replace(SMALL, min_rooms=2, max_rooms=3, frames_per_scene=60)
    scene = make_scene(cfg, seed=21)
    return cfg, scene, make_trajectory(scene, cfg, np.random.default_rng(21))


def test_backprojected_depth_lies_on_the_scene_surfaces(furnished):
    cfg, scene, poses = furnished
    K = intrinsics_matrix(cfg)
    assert len(scene.layout.rooms) >= 2 and len(scene.layout.obstacles) > 10
    points = []
    for T in poses[::6]:
        rgb, depth = scene.render(T, K, cfg.width, cfg.height)
        assert rgb.shape == (cfg.height, cfg.width, 3) and rgb.dtype == np.uint8 and rgb.std() > 5
        assert depth.dtype == np.float32 and (depth > 0).all()  # the rooms are closed: every ray hits
        points.append(_backproject(depth, K, T))
    p = np.concatenate(points)
    solid, inside = _solid_distance(p, scene.layout)
    near = np.minimum.reduce([solid, np.abs(p[:, 2]), np.abs(p[:, 2] - scene.layout.height)])
    assert near.max() < 0.01, f"{(near >= 0.01).sum()} points off every surface, worst {near.max():.3f} m"
    assert inside.min() > -0.01  # nothing seen through an obstacle or a wall
    floor = (solid > 0.02) & (p[:, 2] < 1.0)  # low points off every wall and obstacle: the floor, at z = 0
    assert floor.mean() > 0.01 and np.abs(p[floor, 2]).max() < 1e-3
    assert (p[:, 2] > -1e-3).all() and (p[:, 2] < scene.layout.height + 1e-3).all()


def test_trajectory_stays_in_free_space_and_walks_the_rooms(furnished):
    cfg, scene, poses = furnished
    assert poses.shape == (cfg.frames_per_scene, 4, 4) and np.isfinite(poses).all()
    R = poses[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    xy = poses[:, :2, 3]
    assert scene.is_free(xy, 0.2).all()
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    assert steps.max() < cfg.step_m + 1e-6 and steps.mean() > 0.9 * cfg.step_m
    z = poses[:, 2, 3]
    assert np.abs(z - scene.camera_height).max() < 0.02
    assert cfg.camera_height_min <= scene.camera_height <= cfg.camera_height_max
    # the whole default walk visits every room, through the doors
    long = dataclasses.replace(cfg, frames_per_scene=200)
    walk = make_trajectory(scene, long, np.random.default_rng(1))
    assert scene.is_free(walk[:, :2, 3], 0.2).all()
    rooms = {i for T in walk for i, r in enumerate(scene.layout.rooms)
             if r.interior[0] < T[0, 3] < r.interior[2] and r.interior[1] < T[1, 3] < r.interior[3]}
    assert rooms == set(range(len(scene.layout.rooms)))
    pitch = np.degrees(np.arcsin(walk[:, 2, 2]))  # elevation of the optical axis
    roll = np.degrees(np.arcsin(walk[:, 2, 0]))  # elevation of the image x axis
    assert -9 < pitch.mean() < -1
    assert 0.4 * long.tilt_jitter_deg < roll.std() < 1.6 * long.tilt_jitter_deg
    occupied, origin = scene.occupancy_grid(0.1)
    u, v = ((walk[:, :2, 3] - origin) / 0.1).astype(int).T
    assert not occupied[u, v].any()


def test_depth_noise_grows_with_z_squared():
    cfg = dataclasses.replace(SMALL, edge_hole_prob=0.0)
    rng = np.random.default_rng(0)
    stds = {}
    for z in (1.0, 2.0, 4.0):
        out = apply_depth_noise(np.full((200, 300), z, np.float32), cfg, rng)
        assert out.dtype == np.float32 and (out > 0).all()
        assert np.abs(out * 1000 - np.round(out * 1000)).max() < 1e-3  # millimetre quantisation
        stds[z] = float(np.std(out - z))
        expected = math.hypot(cfg.depth_noise * z * z, 0.001 / math.sqrt(12))
        assert abs(stds[z] / expected - 1) < 0.05, (z, stds[z], expected)
    assert 14 < stds[4.0] / stds[1.0] < 18
    far = apply_depth_noise(np.full((10, 10), 7.0, np.float32), cfg, rng)
    assert (far == 0).all()  # beyond cfg.max_depth_m (6 m)
    clean = apply_depth_noise(np.zeros((10, 10), np.float32), cfg, rng)
    assert (clean == 0).all()


@pytest.mark.parametrize("p", [0.5, 1.0])
def test_depth_holes_appear_on_the_far_side_of_edges(p):
    cfg = dataclasses.replace(SMALL, edge_hole_prob=p, depth_noise=0.0)
    depth = np.full((400, 60), 3.0, np.float32)
    depth[:, :30] = 1.0  # a near surface on the left, a step at column 30
    out = apply_depth_noise(depth, cfg, np.random.default_rng(1))
    holes = out == 0
    assert abs(holes[:, 30].mean() - p) < 0.08  # the far pixel next to the step
    holes[:, 30] = False
    assert not holes.any()
    np.testing.assert_array_equal(out[:, :30], 1.0)


def test_scenes_are_deterministic_and_differ_between_seeds():
    cfg = dataclasses.replace(SMALL, max_rooms=2)
    a, b, c = make_scene(cfg, 8), make_scene(cfg, 8), make_scene(cfg, 9)
    assert json.dumps(a.metadata()) == json.dumps(b.metadata()) != json.dumps(c.metadata())
    ta = make_trajectory(a, cfg, np.random.default_rng(3))
    np.testing.assert_array_equal(ta, make_trajectory(b, cfg, np.random.default_rng(3)))
    K = intrinsics_matrix(cfg)
    ra, rb = a.render(ta[5], K, 64, 48), b.render(ta[5], K, 64, 48)
    np.testing.assert_array_equal(ra[0], rb[0])
    np.testing.assert_array_equal(ra[1], rb[1])
    tc = make_trajectory(c, cfg, np.random.default_rng(3))
    assert not np.array_equal(c.render(tc[5], K, 64, 48)[0], ra[0])
    noise = [apply_depth_noise(ra[1], cfg, np.random.default_rng(s)) for s in (1, 1, 2)]
    np.testing.assert_array_equal(noise[0], noise[1])
    assert not np.array_equal(noise[0], noise[2])
    with pytest.raises(ValueError, match="kind"):
        make_scene(cfg, 8, kind="castle")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("synthetic")
    stats = generate_scene(SMALL, 11, root / "synth_a")
    return root, stats


def _files(folder) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_generate_scene_writes_the_export_layout(written):
    root, stats = written
    folder = root / "synth_a"
    n = SMALL.frames_per_scene
    assert stats["frames"] == n and stats["invalid_frames"] == 1 and stats["seconds"] > 0
    meta = json.loads((folder / "scene.json").read_text())
    assert meta["seed"] == 11 and meta["kind"] == "random" and meta["frames"] == n
    (bad,) = meta["invalid_frames"]
    assert {"rooms", "doors", "walls", "obstacles", "bounds", "camera_height"} <= set(meta["metadata"])
    assert all({"type", "center", "z", "label"} <= set(o) for o in meta["metadata"]["obstacles"])
    K = np.loadtxt(folder / "intrinsic" / "intrinsic_depth.txt")
    np.testing.assert_allclose(K[:3, :3], intrinsics_matrix(SMALL), atol=1e-6)
    np.testing.assert_allclose(np.loadtxt(folder / "intrinsic" / "intrinsic_color.txt"), K)
    np.testing.assert_allclose(np.loadtxt(folder / "intrinsic" / "extrinsic_depth.txt"), np.eye(4))
    assert sorted(int(p.stem) for p in (folder / "color").glob("*.jpg")) == list(range(n))
    for i in range(n):
        rgb = cv2.imread(str(folder / "color" / f"{i}.jpg"), cv2.IMREAD_COLOR)
        depth = cv2.imread(str(folder / "depth" / f"{i}.png"), cv2.IMREAD_UNCHANGED)
        pose = np.loadtxt(folder / "pose" / f"{i}.txt")
        assert rgb.shape == (SMALL.height, SMALL.width, 3)
        assert depth.dtype == np.uint16 and depth.shape == (SMALL.height, SMALL.width)
        assert 0 < depth.max() <= SMALL.max_depth_m * 1000 and (depth > 0).mean() > 0.5
        assert pose.shape == (4, 4)
        if i == bad:
            assert np.isneginf(pose).all()
        else:
            assert np.isfinite(pose).all() and np.allclose(pose[3], [0, 0, 0, 1])
    assert not list(folder.rglob("*.tmp"))


def test_generated_files_are_byte_identical_for_a_seed(written, tmp_path):
    root, _ = written
    generate_scene(SMALL, 11, tmp_path / "again")
    assert _files(root / "synth_a") == _files(tmp_path / "again")
    tiny = dataclasses.replace(SMALL, frames_per_scene=3)
    generate_scene(tiny, 12, tmp_path / "again")  # a shorter scene over the old one: no stale frames stay
    assert (tmp_path / "again" / "color" / "0.jpg").read_bytes() != (root / "synth_a" / "color" / "0.jpg").read_bytes()
    for sub in ("color", "depth", "pose"):
        assert sorted(int(p.stem) for p in (tmp_path / "again" / sub).iterdir()) == [0, 1, 2]


def test_scannet_reader_reads_the_generated_scene(written):
    root, _ = written
    folder = root / "synth_a"
    reader = open_scene(root, "synth_a")
    n = SMALL.frames_per_scene
    assert list(reader.frame_ids) == list(range(n))
    intr = reader.intrinsics
    np.testing.assert_allclose(intr.K_depth, intrinsics_matrix(SMALL), atol=1e-6)
    np.testing.assert_allclose(intr.K_color, intrinsics_matrix(SMALL), atol=1e-6)
    assert tuple(intr.color_size) == tuple(intr.depth_size) == (SMALL.width, SMALL.height)
    np.testing.assert_allclose(intr.T_color_depth, np.eye(4))
    bad = json.loads((folder / "scene.json").read_text())["invalid_frames"]
    for i in range(n):
        pose = reader.read_pose(i)
        if i in bad:
            assert not np.isfinite(pose).any()
        else:
            np.testing.assert_allclose(pose, np.loadtxt(folder / "pose" / f"{i}.txt"), atol=1e-6)
        rgb = cv2.cvtColor(cv2.imread(str(folder / "color" / f"{i}.jpg")), cv2.COLOR_BGR2RGB)
        np.testing.assert_array_equal(reader.read_color(i), rgb)
        np.testing.assert_array_equal(reader.read_depth(i), cv2.imread(str(folder / "depth" / f"{i}.png"),
                                                                       cv2.IMREAD_UNCHANGED))
