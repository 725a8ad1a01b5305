"""Closed-loop episodes on the simulated Jackal: verdicts, episode bags, and replay of a bag through
the real localizer (tiny untrained nets, seeded) reproducing the estimates logged online."""

import numpy as np
import pytest
import torch

from rnr.config import (
    BagsConfig,
    EncoderConfig,
    LocalizerConfig,
    MapConfig,
    ParticleFilterConfig,
    SyntheticConfig,
)
from rnr.data.synthetic import make_scene
from rnr.localization.api import Estimate
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.mapping import GlobalMap, MapEncoder, grid_for_scene, register_frames
from rnr.navigation.episodes import EpisodeRecorder, landmark_pairs, replay_estimates, run_episode, start_poses
from rnr.navigation.methods import heatmap_confidence
from rnr.navigation.navigator import GoalNotFound, Navigator
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap
from rnr.navigation.sim import SimRobot
from tests.conftest import nav_config

NAV = nav_config(max_steps=120)


@pytest.fixture(scope="module")
def lab():
    scene = make_scene(SyntheticConfig(), seed=0, kind="laboratory")
    occ_grid, origin = scene.occupancy_grid(NAV.occupancy.occupancy_resolution)
    occ = OccupancyMap(np.where(occ_grid, OCCUPIED, FREE).astype(np.uint8), origin, NAV.occupancy.occupancy_resolution)
    return scene, occ


class TruePose:
    """Reads the simulator's true pose: isolates the episode logic from localization errors."""

    def __init__(self, robot):
        self.robot = robot

    def reset(self, initial=None):
        pass

    def step(self, rgb, depth, odometry_delta, tilt=None):
        return Estimate(*self.robot.pose, converged=True, ms=0.1)


def test_ordered_landmark_pairs():
    pairs = landmark_pairs(["a", "b", "c", "d", "e"])
    assert len(pairs) == 20 and ("a", "b") in pairs and ("b", "a") in pairs and ("a", "a") not in pairs


def test_an_episode_with_the_true_pose_reaches_the_goal_and_is_recorded(lab, tmp_path):
    scene, occ = lab
    start, goal = scene.landmarks[0], scene.landmarks[1]
    robot = SimRobot(scene, NAV, seed=1)
    nav = Navigator(TruePose(robot), occ, NAV, lambda rgb, depth, tilt: (goal.pose, 1.0))
    recorder = EpisodeRecorder()
    result = run_episode(robot, nav, "laboratory", "oracle", start.name, goal.name, NAV, on_frame=recorder)
    assert result.success and result.reason == "success", result.reason
    assert result.final_error_m < NAV.sim.success_m and result.actions[-1] == "STOP"
    assert len(recorder.frames) == result.steps == len(result.truth)
    info = recorder.write(tmp_path / "bag", BagsConfig(), robot.tilt)
    assert info["frames"] == result.steps


def test_a_goal_that_matches_nothing_ends_the_episode_without_driving(lab):
    scene, occ = lab
    robot = SimRobot(scene, NAV, seed=2)
    nav = Navigator(TruePose(robot), occ, NAV, lambda rgb, depth, tilt: (scene.landmarks[1].pose, 0.001))
    result = run_episode(robot, nav, "laboratory", "oracle", scene.landmarks[0].name, scene.landmarks[1].name, NAV)
    assert not result.success and result.reason == "goal_not_found:low_confidence" and result.steps == 0


class LateStart:
    """A goal locator that also locates starts: the goal, then 'ambiguous' until its third start check."""

    locates_start, min_confidence = True, 0.5

    def __init__(self, goal, robot):
        self.goal, self.robot, self.calls = goal, robot, 0

    def __call__(self, rgb, depth, tilt):
        self.calls += 1
        if self.calls == 1:
            return self.goal.pose, 1.0
        if self.calls < 4:
            raise GoalNotFound("two places fit", "ambiguous")
        return self.robot.pose + np.array([0.05, -0.05, 0.02]), 0.9


@pytest.mark.parametrize("late_start", [False, True])
def test_replaying_an_episode_bag_reproduces_the_online_estimates(lab, tmp_path, late_start):
    scene, occ = lab
    robot = SimRobot(scene, NAV, seed=3)
    start, goal = scene.landmarks[0], scene.landmarks[2]
    # a small map from views around the start, tiny untrained nets: the replay must match bit for bit-ish
    torch.manual_seed(0)
    map_cfg = MapConfig(size=64)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=True, pe=True).eval()
    views = [start.pose + np.array([0.0, 0.0, a]) for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    frames = [robot.render(v) for v in views]
    from rnr.navigation.sim import camera_pose

    poses = np.stack([camera_pose(v, robot.tilt) for v in views])
    grid = grid_for_scene(poses, map_cfg)
    gmap = GlobalMap.empty(grid, map_cfg, 4, weight=True, pe=True)
    rgb = torch.from_numpy(np.stack([f[0] for f in frames])).permute(0, 3, 1, 2).float() / 255
    depth = torch.from_numpy(np.stack([f[1] for f in frames]))
    with torch.no_grad():
        local = register_frames(encoder, rgb, depth, torch.from_numpy(robot.K).float(),
                                torch.from_numpy(poses).float(), grid, map_cfg)
    gmap.add(local.S, local.N)
    loc_cfg = LocalizerConfig(window=12, rotations=8, feature_dim=4, unet_width=4, unet_levels=2, head_width=2)
    net = LocalizationNet(loc_cfg, 4, "weighted").eval()

    def localizer():
        return CorrelationLocalizer(encoder, net, gmap, robot.K, loc_cfg, ParticleFilterConfig(particles=200),
                                    seed=5, tilt=robot.tilt, recovery_at_known_start=False)

    cfg = nav_config(max_steps=8, start_check_every=2)
    locate = LateStart(goal, robot) if late_start else (lambda rgb, depth, tilt: (goal.pose, 1.0))
    nav = Navigator(localizer(), occ, cfg, locate)
    recorder = EpisodeRecorder()
    result = run_episode(robot, nav, "laboratory", "pf", start.name, goal.name, cfg, on_frame=recorder)
    assert result.steps >= 2
    starts = start_poses(result.events)
    if late_start:  # checked at frames 0, 2 and 4 of the look-around; found at 4, and the filter restarted there
        checks = [e for e in result.events if e["kind"] == "start_check"]
        assert [(e["step"], e["found"]) for e in checks] == [(0, False), (2, False), (4, True)]
        assert list(starts) == [4] and nav.localizer.filter.recovery is False
        np.testing.assert_allclose(recorder.estimates[4][:2], starts[4][:2], atol=0.5)
    else:
        assert starts == {} and nav.localizer.filter.recovery is True
    recorder.write(tmp_path / "bag", BagsConfig(), robot.tilt)
    replayed = replay_estimates(tmp_path / "bag", BagsConfig(), localizer(), robot.tilt, starts)
    np.testing.assert_allclose(replayed, np.stack(recorder.estimates), atol=1e-6)
    if late_start:  # without the restart the replay goes its own way from frame 4
        free = replay_estimates(tmp_path / "bag", BagsConfig(), localizer(), robot.tilt)
        np.testing.assert_allclose(free[:4], replayed[:4], atol=1e-6)
        assert not np.allclose(free[4:], replayed[4:], atol=1e-3)


def test_heatmap_confidence_is_high_for_a_peak_and_low_for_a_flat_heatmap():
    from rnr.localization.heatmap import Heatmap

    peak = torch.full((8, 20, 20), -30.0)
    peak[2, 10, 10] = 0.0
    best, mass = heatmap_confidence(Heatmap(torch.log_softmax(peak.flatten(), 0).view(8, 20, 20), (0.0, 0.0), 0.25))
    assert mass > 0.99 and np.allclose(best[:2], [2.625, 2.625])
    flat = torch.log_softmax(torch.zeros(8 * 20 * 20), 0).view(8, 20, 20)
    _, mass = heatmap_confidence(Heatmap(flat, (0.0, 0.0), 0.25))
    assert mass < 0.05
