"""Particle filter (eq. 9) on synthetic heatmaps: convergence, resampling, yaw wrap, kidnapping, determinism."""

import math

import numpy as np
import pytest
import torch

from rnr.config import ParticleFilterConfig
from rnr.localization.heatmap import Heatmap
from rnr.localization.particle_filter import (
    ParticleFilter,
    cluster_pose_stats,
    heaviest_cluster,
    heaviest_cluster_reference,
    systematic_resample,
    systematic_resample_reference,
    weighted_pose_stats,
)
from rnr.localization.pose import angle_error_deg, apply_delta, body_delta

R, U, V, S = 18, 48, 48, 0.25  # 12 m x 12 m
ORIGIN = (-6.0, -6.0)


def bump_heatmap(truth, sigma_xy=0.3, sigma_yaw_deg=15.0, ghost=None):
    """A log-softmax Gaussian bump around ``truth`` (x, y, alpha); optionally a weaker ghost bump."""
    u = torch.arange(U, dtype=torch.float64)
    x = ORIGIN[0] + (u + 0.5) * S
    y = ORIGIN[1] + (u + 0.5) * S
    a = torch.arange(R, dtype=torch.float64) * 2 * math.pi / R

    def bump(p, scale):
        dxy = (x.view(1, U, 1) - p[0]) ** 2 + (y.view(1, 1, V) - p[1]) ** 2
        da = torch.remainder(a - p[2] + math.pi, 2 * math.pi) - math.pi
        return scale - dxy / (2 * sigma_xy ** 2) - (da.view(R, 1, 1) ** 2) / (2 * math.radians(sigma_yaw_deg) ** 2)

    logits = bump(truth, 0.0)
    if ghost is not None:
        logits = torch.logaddexp(logits, bump(ghost, -1.0))
    return Heatmap(torch.log_softmax(logits.reshape(-1), 0).reshape(R, U, V).float(), ORIGIN, S)


def trajectory(n, start=(-3.0, -2.0, 0.3), step=0.15, turn_deg=4.0):
    poses = [np.array(start)]
    for _ in range(n - 1):
        poses.append(apply_delta(poses[-1], np.array([step, 0.0, math.radians(turn_deg)])))
    return np.stack(poses)


def run(pf, truths, rng, odo_xy=0.02, odo_yaw_deg=1.0, kidnap_at=None):
    errors = []
    for i, truth in enumerate(truths):
        if i > 0:
            delta = body_delta(truths[i - 1], truth)
            if kidnap_at is not None and i == kidnap_at:
                delta = np.zeros(3)  # the robot does not know it was carried away
            noisy = delta + rng.normal(0, [odo_xy, odo_xy, math.radians(odo_yaw_deg)])
            pf.predict(noisy)
        pf.update(bump_heatmap(torch.as_tensor(truth)))
        est = pf.estimate()
        errors.append((math.hypot(est.x - truth[0], est.y - truth[1]), float(angle_error_deg(est.yaw, truth[2]))))
    return np.array(errors)


def small_cfg(**kw):
    return ParticleFilterConfig(particles=kw.pop("particles", 500), **kw)


def test_converges_to_moving_truth():
    pf = ParticleFilter(small_cfg(), seed=0)
    assert not pf.initialised
    errors = run(pf, trajectory(30), np.random.default_rng(0))
    assert pf.initialised
    assert errors[-10:, 0].max() < 0.15, errors[-10:, 0]
    assert errors[-10:, 1].max() < 5.0, errors[-10:, 1]
    assert pf.estimate().converged
    assert pf.estimate().covariance.shape == (3, 3)


def test_ghost_peak_does_not_win_with_odometry():
    """A heatmap with a second, weaker mode: the filter stays on the true track."""
    truths = trajectory(25)
    pf = ParticleFilter(small_cfg(), seed=1)
    rng = np.random.default_rng(1)
    for i, truth in enumerate(truths):
        if i > 0:
            pf.predict(body_delta(truths[i - 1], truth) + rng.normal(0, [0.02, 0.02, 0.02]))
        ghost = torch.tensor([truth[0] + 3.0, truth[1] + 2.0, truth[2] + 1.0]) if i >= 5 else None
        pf.update(bump_heatmap(torch.as_tensor(truth), ghost=ghost))
    est = pf.estimate()
    assert math.hypot(est.x - truths[-1][0], est.y - truths[-1][1]) < 0.2


def test_systematic_resample_equals_reference():
    g = torch.Generator().manual_seed(3)
    for n in (1, 7, 100, 1000):
        w = torch.rand(n, generator=g, dtype=torch.float64) ** 4
        w[torch.rand(n, generator=g) < 0.3] = 0.0
        if w.sum() == 0:
            w[0] = 1.0
        w = w / w.sum()
        for u0 in (0.0, 0.37, 0.999999):
            fast = systematic_resample(w, u0)
            assert torch.equal(fast, systematic_resample_reference(w, u0))
            assert bool((w[fast] > 0).all())
    one_hot = torch.zeros(10, dtype=torch.float64)
    one_hot[6] = 1.0
    assert torch.equal(systematic_resample(one_hot, 0.5), torch.full((10,), 6))


def test_yaw_mean_across_pi():
    p = torch.tensor([[0.0, 0.0, math.pi - 0.05], [0.0, 0.0, -math.pi + 0.05]], dtype=torch.float64)
    mean, cov = weighted_pose_stats(p, torch.tensor([0.5, 0.5], dtype=torch.float64))
    assert abs(abs(mean[2]) - math.pi) < 1e-9
    assert cov[2, 2] == pytest.approx(0.05 ** 2, rel=1e-2)
    mean, _ = weighted_pose_stats(p, torch.tensor([0.75, 0.25], dtype=torch.float64))
    assert 0 < mean[2] < math.pi and angle_error_deg(mean[2], math.pi - 0.025) < 0.1


def test_tracks_through_the_yaw_wrap():
    truths = trajectory(24, start=(-2.0, -3.0, math.radians(150)), step=0.1, turn_deg=5.0)  # 150 deg -> -115 deg
    pf = ParticleFilter(small_cfg(), seed=2)
    errors = run(pf, truths, np.random.default_rng(2))
    assert errors[8:, 1].max() < 6.0, errors[:, 1]
    assert errors[8:, 0].max() < 0.2


def test_kidnapped_robot_recovers_by_injection():
    truths = trajectory(40)
    truths[20:] += np.array([4.0, 3.0, 2.0])  # teleported between frames 19 and 20
    truths[20:, 2] = np.remainder(truths[20:, 2] + math.pi, 2 * math.pi) - math.pi
    pf = ParticleFilter(small_cfg(), seed=4)
    errors = run(pf, truths, np.random.default_rng(4), kidnap_at=20)
    assert errors[15:20, 0].max() < 0.2
    assert errors[20, 0] > 3.0
    recovered = [i for i in range(20, 40) if errors[i:, 0].max() < 0.5]
    # w_fast has to fall below the slowly adapting w_slow first (AMCL), then injection pulls the filter back
    assert recovered and recovered[0] <= 30, errors[20:, 0]


def test_without_recovery_the_filter_never_injects_and_stays_lost():
    truths = trajectory(40)
    truths[20:] += np.array([4.0, 3.0, 2.0])
    truths[20:, 2] = np.remainder(truths[20:, 2] + math.pi, 2 * math.pi) - math.pi
    pf = ParticleFilter(small_cfg(), seed=4)
    pf.recovery = False
    injected = []
    update = pf.update

    def counting_update(*args, **kwargs):
        update(*args, **kwargs)
        injected.append(pf.last_injected)

    pf.update = counting_update
    errors = run(pf, truths, np.random.default_rng(4), kidnap_at=20)
    assert errors[15:20, 0].max() < 0.2
    assert sum(injected) == 0 and errors[30:, 0].min() > 3.0  # the same run recovers with injection (above)
    pf.reset()
    assert pf.recovery is False  # reset keeps the switch


def test_seeded_determinism_and_errors():
    truths = trajectory(8)
    a = ParticleFilter(small_cfg(), seed=7)
    b = ParticleFilter(small_cfg(), seed=7)
    ea = run(a, truths, np.random.default_rng(0))
    eb = run(b, truths, np.random.default_rng(0))
    assert np.array_equal(ea, eb) and torch.equal(a.particles, b.particles)
    c = ParticleFilter(small_cfg(), seed=8)
    run(c, truths, np.random.default_rng(0))
    assert not torch.equal(a.particles, c.particles)
    a.reset()
    assert not a.initialised
    with pytest.raises(RuntimeError, match="no particles"):
        a.estimate()
    a.initialise(bump_heatmap(torch.as_tensor(truths[0])))
    with pytest.raises(ValueError, match="not finite"):
        a.predict(np.array([0.1, math.nan, 0.0]))


def test_an_extra_likelihood_settles_an_ambiguous_heatmap():
    """Two equal heatmap modes: the extra per-particle term (another sensor) decides between them."""
    truths = trajectory(25)
    offset = np.array([3.0, 2.0, 0.0])  # a translated copy of the track: odometry fits both

    def two_modes(truth):
        hm_true = bump_heatmap(torch.as_tensor(truth)).log_prob.double()
        hm_ghost = bump_heatmap(torch.as_tensor(truth + offset)).log_prob.double()
        return Heatmap((torch.logaddexp(hm_true, hm_ghost) - math.log(2)).float(), ORIGIN, S)

    def run_with(extra_for, target=(0.0, 0.0, 0.0)):
        pf = ParticleFilter(small_cfg(), seed=2)
        rng = np.random.default_rng(2)
        for i, truth in enumerate(truths):
            if i > 0:
                pf.predict(body_delta(truths[i - 1], truth) + rng.normal(0, [0.02, 0.02, 0.02]))
            pf.update(two_modes(truth), extra_for(truth))
        est = pf.estimate()
        goal = truths[-1] + np.asarray(target)
        return math.hypot(est.x - goal[0], est.y - goal[1])

    def near(shift):
        return lambda truth: lambda p: -((p[:, 0] - truth[0] - shift[0]) ** 2
                                         + (p[:, 1] - truth[1] - shift[1]) ** 2) / (2 * 0.5 ** 2)

    assert run_with(near(np.zeros(3))) < 0.2
    assert run_with(near(offset), target=offset) < 0.2  # the same heatmaps, the other mode
    pf = ParticleFilter(small_cfg(), seed=0)
    pf.update(bump_heatmap(torch.tensor([0.0, 0.0, 0.0])))
    with pytest.raises(ValueError, match="extra_log_likelihood"):
        pf.update(bump_heatmap(torch.tensor([0.0, 0.0, 0.0])), lambda p: torch.zeros(3))


def two_modes(n_a=600, n_b=400, seed=0):
    """Particles [n_a + n_b, 3] in two modes 3 m apart, equal weights: mode a at (1, 1, 170 deg), b at (4, 1, 0)."""
    g = torch.Generator().manual_seed(seed)
    a = torch.tensor([1.0, 1.0, math.radians(170)]) + torch.randn(n_a, 3, generator=g, dtype=torch.float64) * \
        torch.tensor([0.08, 0.08, math.radians(5)])
    b = torch.tensor([4.0, 1.0, 0.0]) + torch.randn(n_b, 3, generator=g, dtype=torch.float64) * \
        torch.tensor([0.08, 0.08, math.radians(5)])
    p = torch.cat([a, b]).double()
    p[:, 2] = torch.remainder(p[:, 2] + math.pi, 2 * math.pi) - math.pi  # mode a straddles the yaw wrap
    return p, torch.full((n_a + n_b,), 1.0 / (n_a + n_b), dtype=torch.float64)


def test_heaviest_cluster_equals_reference():
    for seed in range(4):
        g = torch.Generator().manual_seed(seed)
        p = torch.rand(300, 3, generator=g, dtype=torch.float64) * torch.tensor([3.0, 2.0, 2 * math.pi]) - \
            torch.tensor([1.0, 1.0, math.pi])
        w = torch.rand(300, generator=g, dtype=torch.float64)
        w = w / w.sum()
        for cell, bins in ((0.25, 12), (0.5, 36), (1.0, 3)):
            assert torch.equal(heaviest_cluster(p, w, cell, bins), heaviest_cluster_reference(p, w, cell, bins))
    p, w = two_modes()
    assert torch.equal(heaviest_cluster(p, w, 0.25, 12), heaviest_cluster_reference(p, w, 0.25, 12))


def test_cluster_read_out_takes_the_heavier_mode_where_the_mean_lies_between():
    p, w = two_modes()
    mean, _ = weighted_pose_stats(p, w)
    assert abs(mean[0] - 2.2) < 0.1  # between the modes, where no particle is
    pose, cov, mass = cluster_pose_stats(p, w, 0.25, 12)
    assert math.hypot(pose[0] - 1.0, pose[1] - 1.0) < 0.05 and angle_error_deg(pose[2], math.radians(170)) < 2.0
    assert mass == pytest.approx(0.6, abs=0.03)
    assert cov[0, 0] > 0.4 * 3.0 ** 2 * 0.9  # the other mode's 40 % of the mass shows as uncertainty
    # the heavier mode wins when it is the second one, too
    pose_b, _, _ = cluster_pose_stats(*two_modes(n_a=300, n_b=700), 0.25, 12)
    assert math.hypot(pose_b[0] - 4.0, pose_b[1] - 1.0) < 0.05


def test_cluster_read_out_equals_the_mean_for_one_compact_mode():
    g = torch.Generator().manual_seed(1)
    p = torch.tensor([2.0, -1.0, 0.5]) + torch.randn(500, 3, generator=g, dtype=torch.float64) * 0.03
    w = torch.full((500,), 1 / 500, dtype=torch.float64)
    pose, cov, mass = cluster_pose_stats(p, w, 0.25, 12)
    mean, cov_mean = weighted_pose_stats(p, w)
    assert mass == pytest.approx(1.0)
    np.testing.assert_allclose(pose, mean, atol=1e-12)
    np.testing.assert_allclose(cov[:2, :2], cov_mean[:2, :2], atol=1e-12)


def test_filter_with_cluster_estimate_beats_the_mean_on_an_ambiguous_start():
    """Two equal heatmap modes 4 m apart at the first frame; the mean reports the empty middle,
    the cluster read-out one of the modes; once odometry has settled it, both agree on the truth."""
    truths = trajectory(12)
    ghost = truths[0] + np.array([4.0, 0.0, 0.0])
    hm = bump_heatmap(torch.as_tensor(truths[0]), ghost=torch.as_tensor(ghost))
    first = {}
    for kind in ("mean", "cluster"):
        pf = ParticleFilter(small_cfg(estimate=kind), seed=3)
        pf.update(hm)
        first[kind] = pf.estimate()
    # the ghost is weaker (scale -1), so the truth's mode holds most particles
    assert math.hypot(first["cluster"].x - truths[0][0], first["cluster"].y - truths[0][1]) < 0.2
    assert math.hypot(first["mean"].x - truths[0][0], first["mean"].y - truths[0][1]) > 0.5
    assert not first["cluster"].converged
    errors = run(ParticleFilter(small_cfg(estimate="cluster"), seed=3), truths, np.random.default_rng(3))
    assert errors[4:, 0].max() < 0.2


def test_estimate_reads_the_filter_out_either_way_without_changing_it():
    truths = trajectory(3)
    pf = ParticleFilter(small_cfg(), seed=4)  # estimate: mean by default
    pf.update(bump_heatmap(torch.as_tensor(truths[0]), ghost=torch.as_tensor(truths[0] + np.array([4.0, 0, 0]))))
    particles = pf.particles.clone()
    mean, cluster = pf.estimate(), pf.estimate("cluster")
    assert torch.equal(pf.particles, particles)
    pose, _, _ = cluster_pose_stats(pf.particles, pf.weights, 0.25, 12)
    np.testing.assert_allclose(cluster.xya, pose, atol=0)
    np.testing.assert_allclose(pf.estimate("mean").xya, mean.xya, atol=0)
    with pytest.raises(ValueError, match="read_out"):
        pf.estimate("median")
