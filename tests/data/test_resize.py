import json

import numpy as np
import pytest

from rnr.config import ResizeConfig
from rnr.data.prepare import check_frames
from rnr.data.resize import FrameResampler, map_frame_indices, resize_scene, resized_camera
from rnr.data.scannet import open_scene
from rnr.data.scannet_layout import SceneIntrinsics
from rnr.data.store import load_scene
from rnr.geometry import backproject, project, transform_points


@pytest.mark.parametrize(
    "fx, cx, cy, size, expected",
    [
        (577.591, 318.905, 242.684, (640, 480), (137, 102)),  # ScanNet depth (the paper: 134 x 102)
        (525.0, 319.5, 239.5, (640, 480), (152, 113)),  # Kinect v1: the paper's 152 x 113
    ],
)
def test_resized_camera_sizes(fx, cx, cy, size, expected):
    K = np.array([[fx, 0, cx], [0, fx, cy], [0, 0, 1.0]])
    cam = resized_camera(K, size, focal=128.0, crop=2)
    assert cam.size == expected
    assert cam.K[0, 0] == cam.K[1, 1] == 128.0
    # the principal ray stays the principal ray (pixel centres scale about the image corner)
    sx = 128.0 / fx
    assert cam.K[0, 2] == pytest.approx((cx + 0.5) * sx - 0.5 - 2)


def test_map_frames_are_uniform_and_at_least_one():
    idx = map_frame_indices(200, 0.1)
    assert len(idx) == 20 and idx[0] == 0 and idx[-1] == 199
    assert np.all(np.diff(idx) >= 9)
    assert list(map_frame_indices(3, 0.1)) == [0]


@pytest.fixture(scope="module")
def resized_fixture(fixture_dir, tmp_path_factory):
    """The real fixture (export form) through the resize stage with ``up: auto``."""
    root = fixture_dir / "export"
    reader = open_scene(root, "scene_sun3d_studyroom")
    kept, dropped = check_frames(reader, max_frames=0, skip_bad=False)
    entry = {"name": reader.name, "root": str(root), "format": "export", "frames": kept}
    out = tmp_path_factory.mktemp("resized") / "scene.npz"
    info = resize_scene(entry, "auto", ResizeConfig(), out)
    return load_scene(out), info, dropped


def test_fixture_resized_intrinsics_and_sizes(resized_fixture):
    scene, info, dropped = resized_fixture
    assert dropped["invalid_pose"] == [17]
    assert 17 not in scene.frame_ids.tolist() and len(scene) == 49
    assert scene.K[0, 0] == scene.K[1, 1] == 128.0
    # SUN3D depth at fx = 570.34: floor(640 * 0.2244) - 4 = 139, floor(480 * 0.2244) - 4 = 103
    assert scene.rgb.shape == (49, 103, 139, 3) and scene.depth.shape == (49, 103, 139)
    assert info["size"] == [139, 103]
    assert len(scene.map_frames) == 5


def test_fixture_up_auto_finds_gravity_and_floor(resized_fixture, fixture_dir):
    scene, info, _ = resized_fixture
    meta = json.loads((fixture_dir / "fixture_meta.json").read_text())
    reference = np.asarray(meta["world_frame_estimate"]["up_world"])
    up = np.asarray(info["gravity"]["up"])
    angle = np.degrees(np.arccos(np.clip(up @ reference / np.linalg.norm(reference), -1, 1)))
    assert angle < 3.0, f"up is {angle:.2f} deg from the plane-fit estimate"
    # after alignment the aligned world's z axis is the estimated up
    assert np.allclose(scene.T_align[:3, :3] @ up, [0, 0, 1], atol=1e-6)
    # cameras about 1.54 m over the floor; near-range points below the cameras reach the floor at z ~ 0
    heights = scene.poses[:, 2, 3]
    assert 1.35 < np.median(heights) < 1.75
    zs = []
    for k in range(0, len(scene), 6):
        pts = backproject(scene.depth_m[k], scene.K)
        near = (scene.depth_m[k] > 0) & (scene.depth_m[k] < 2.5)
        zs.append(transform_points(scene.poses[k], pts[near])[:, 2])
    zs = np.concatenate(zs)
    assert abs(np.percentile(zs, 2)) < 0.15, f"lowest near points at z = {np.percentile(zs, 2):.3f}"


def test_fixture_resized_frames_agree_across_neighbours(resized_fixture):
    """A point seen in frame k lands on the same surface in frame k+1 (poses, axes and K end to end)."""
    scene, _, _ = resized_fixture
    errors = []
    for k in range(0, len(scene) - 1, 4):
        d0, d1 = scene.depth_m[k], scene.depth_m[k + 1]
        pts = backproject(d0, scene.K)[d0 > 0]
        world = transform_points(scene.poses[k], pts)
        cam1 = transform_points(np.linalg.inv(scene.poses[k + 1]), world)
        uv, z = project(cam1, scene.K)
        u, v = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
        h, w = d1.shape
        ok = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        measured = d1[v[ok], u[ok]]
        good = measured > 0
        errors.append(np.abs(measured[good] - z[ok][good]))
    err = np.concatenate(errors)
    assert np.median(err) < 0.05, f"median disagreement {np.median(err):.3f} m"


@pytest.mark.parametrize("baseline_m", [0.0, 0.05])
def test_colour_is_registered_to_depth(baseline_m):
    """Colour at another resolution, focal length, principal point (and position) lands on the depth pixels."""
    from rnr.config import SyntheticConfig
    from rnr.data.synthetic import make_scene, make_trajectory

    cfg = SyntheticConfig(width=160, height=120, fx=144.4, fy=144.4, cx=79.7, cy=60.7, frames_per_scene=4,
                          max_rooms=1)
    scene = make_scene(cfg, seed=3)
    T = make_trajectory(scene, cfg, np.random.default_rng(3))[1]
    K_d = np.array([[cfg.fx, 0, cfg.cx], [0, cfg.fy, cfg.cy], [0, 0, 1.0]])
    K_c = np.array([[600.0, 0, 330.0], [0, 600.0, 235.0], [0, 0, 1.0]])
    ext_c = np.eye(4)
    ext_c[0, 3] = baseline_m  # colour camera to the right of the depth camera
    color_hi, _ = scene.render(T @ ext_c, K_c, 640, 480)
    _, depth_m = scene.render(T, K_d, 160, 120)
    intr = SceneIntrinsics(K_color=K_c, K_depth=K_d, color_size=(640, 480), depth_size=(160, 120),
                           extrinsic_color=ext_c, extrinsic_depth=np.eye(4))
    res = FrameResampler(intr, ResizeConfig(focal=64.0, crop_px=1))
    depth_mm = res.depth(np.round(depth_m * 1000).astype(np.uint16))
    rgb = res.color(color_hi, depth_mm)
    w, h = res.cam.size
    direct, direct_depth = scene.render(T, res.cam.K, w, h)
    err = np.abs(rgb.astype(float) - direct.astype(float))
    assert np.median(err) < 12, f"median colour error {np.median(err):.1f}"
    valid = depth_mm > 0
    assert np.median(np.abs(depth_mm[valid] / 1000 - direct_depth[valid])) < 0.01
    # a shifted colour camera would not line up: the registration test can fail
    shifted = FrameResampler(SceneIntrinsics(K_color=K_c + np.array([[0, 0, 25.0], [0, 0, 0], [0, 0, 0]]),
                                             K_depth=K_d, color_size=(640, 480), depth_size=(160, 120),
                                             extrinsic_color=ext_c, extrinsic_depth=np.eye(4)),
                             ResizeConfig(focal=64.0, crop_px=1))
    worse = np.abs(shifted.color(color_hi, depth_mm).astype(float) - direct.astype(float))
    assert np.mean(worse) > 1.5 * np.mean(err)
