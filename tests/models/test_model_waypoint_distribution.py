"""The composite waypoint distribution: log-prob decomposition, mode, sampling, entropies."""

from __future__ import annotations

import math

import pytest
import torch

from waypoint_vln.models.distributions import (
    STOP_INDEX,
    BinnedCategorical,
    FixedValue,
    TruncatedNormal,
    WaypointActionBatch,
    WaypointDistribution,
)

N = 5
OFFSETS = torch.deg2rad(torch.linspace(-15, 15, 7))
DISTANCES = torch.linspace(0.25, 2.75, 6)
MAX_OFF = math.radians(15)


def _continuous(seed=0, requires_grad=False):
    g = torch.Generator().manual_seed(seed)
    pano = torch.randn(N, 13, generator=g)
    off_loc = (torch.rand(N, 12, generator=g) - 0.5) * 0.4
    off_scale = torch.rand(N, 12, generator=g) * 0.2 + 0.01
    dist_loc = torch.rand(N, 12, generator=g) * 3.5 + 0.3
    dist_scale = torch.rand(N, 12, generator=g) + 0.05
    params = [pano, off_loc, off_scale, dist_loc, dist_scale]
    for p in params:
        p.requires_grad_(requires_grad)
    d = WaypointDistribution(pano, TruncatedNormal(off_loc, off_scale, -MAX_OFF, MAX_OFF),
                             TruncatedNormal(dist_loc, dist_scale, 0.25, 4.0))
    return d, params


def _discrete(seed=0, pano_scale=1.0):
    g = torch.Generator().manual_seed(seed)
    return WaypointDistribution(
        torch.randn(N, 13, generator=g) * pano_scale,
        BinnedCategorical(torch.randn(N, 12, 7, generator=g), OFFSETS),
        BinnedCategorical(torch.randn(N, 12, 6, generator=g), DISTANCES),
    )


def _action(stop, frame, offset, distance):
    stop = torch.tensor(stop)
    return WaypointActionBatch(stop=stop, frame=torch.where(stop, -1, torch.tensor(frame)),
                               offset=torch.tensor(offset), distance=torch.tensor(distance))


def test_log_prob_decomposes_into_pano_offset_distance():
    d, (pano, off_loc, off_scale, dist_loc, dist_scale) = _continuous()
    a = _action([False, True, False, False, True], [3, 0, 11, 0, 5], [0.1, 0.0, -0.2, 0.0, 0.0], [1.0, 0.0, 3.9, 0.3, 0.0])
    lp = d.log_prob(a)
    logp = torch.log_softmax(pano, -1)
    for n in range(N):
        if a.stop[n]:
            expected = logp[n, STOP_INDEX]
        else:
            f = int(a.frame[n])
            off = TruncatedNormal(off_loc[n, f], off_scale[n, f], -MAX_OFF, MAX_OFF).log_prob(a.offset[n])
            dist = TruncatedNormal(dist_loc[n, f], dist_scale[n, f], 0.25, 4.0).log_prob(a.distance[n])
            expected = logp[n, f] + off + dist
        torch.testing.assert_close(lp[n], expected)
    parts = d.log_prob_components(a)
    torch.testing.assert_close(parts["pano"] + parts["offset"] + parts["distance"], lp)
    assert (parts["offset"][a.stop] == 0).all() and (parts["distance"][a.stop] == 0).all()


def test_log_prob_projects_labels_onto_support():
    d, _ = _continuous()
    a = _action([False] * N, [0] * N, [0.3, -0.3, 0.0, 0.0, 0.0], [5.0, 0.1, 1.0, 1.0, 1.0])  # beyond the bounds
    assert torch.isfinite(d.log_prob(a)).all()
    disc = _discrete()
    a2 = _action([False] * N, [2] * N, [math.radians(6.0)] * N, [0.9] * N)  # nearest bins: 5 deg, 0.75 m
    a3 = _action([False] * N, [2] * N, [math.radians(5.0)] * N, [0.75] * N)
    torch.testing.assert_close(disc.log_prob(a2), disc.log_prob(a3))


def test_mode_is_deterministic_and_most_probable():
    d = _discrete()
    m1, m2 = d.mode(), d.mode()
    for field in ("stop", "frame", "offset", "distance"):
        assert torch.equal(getattr(m1, field), getattr(m2, field))
    pano = d.pano_logits.argmax(-1)
    assert torch.equal(m1.pano_index, pano)
    for n in range(N):
        if not m1.stop[n]:
            f = int(m1.frame[n])
            assert m1.offset[n] == OFFSETS[d.offset.logits[n, f].argmax()]
            assert m1.distance[n] == DISTANCES[d.distance.logits[n, f].argmax()]


def test_sampling_is_reproducible_with_a_generator():
    d, _ = _continuous()
    a = d.sample(torch.Generator().manual_seed(7))
    b = d.sample(torch.Generator().manual_seed(7))
    assert torch.equal(a.frame, b.frame) and torch.equal(a.offset, b.offset) and torch.equal(a.distance, b.distance)
    ok = ~a.stop
    assert (a.offset[ok].abs() <= MAX_OFF + 1e-6).all() and ((a.distance[ok] >= 0.25) & (a.distance[ok] <= 4.0)).all()
    assert (a.distance[a.stop] == 0).all() and (a.frame[a.stop] == -1).all()


def test_joint_entropy_matches_monte_carlo_for_discrete_heads():
    d = _discrete(seed=4)
    k = 4000  # the same N distributions repeated k times, sampled in one batch
    big = WaypointDistribution(d.pano_logits.repeat(k, 1), BinnedCategorical(d.offset.logits.repeat(k, 1, 1), OFFSETS),
                               BinnedCategorical(d.distance.logits.repeat(k, 1, 1), DISTANCES))
    a = big.sample(torch.Generator().manual_seed(5))
    mc = -big.log_prob(a).view(k, N).mean(0)
    ent = d.entropy()
    total = ent["pano"] + ent["offset"] + ent["distance"]
    torch.testing.assert_close(mc, total, atol=0.1, rtol=0.0)


def test_entropy_with_action_is_the_chosen_frames_head():
    d, (_, _, off_scale, _, _) = _continuous()
    a = _action([False, True, False, False, False], [4, 0, 1, 2, 3], [0.0] * N, [1.0] * N)
    ent = d.entropy(a)
    assert ent["offset"][1] == 0 and ent["distance"][1] == 0
    torch.testing.assert_close(ent["offset"][0], TruncatedNormal(d.offset.loc[0, 4], off_scale[0, 4], -MAX_OFF, MAX_OFF).entropy())


def test_offset_magnitude_is_differentiable():
    d, (_, off_loc, _, _, _) = _continuous(requires_grad=True)
    a = _action([False, False, True, False, False], [1, 2, 0, 3, 4], [0.0] * N, [1.0] * N)
    mag = d.offset_magnitude(a)
    assert mag[2] == 0 and (mag[[0, 1, 3, 4]] > 0).all()
    mag.sum().backward()
    assert off_loc.grad[0, 1] != 0 and off_loc.grad[0, 0] == 0


def test_fixed_heads_give_fixed_values_and_zero_log_prob():
    pano = torch.randn(N, 13)
    d = WaypointDistribution(pano, FixedValue(0.0, (N, 12), pano.device, pano.dtype), FixedValue(0.25, (N, 12), pano.device, pano.dtype))
    a = d.sample(torch.Generator().manual_seed(0))
    assert ((a.distance == 0.25) | a.stop).all() and (a.offset == 0).all()
    torch.testing.assert_close(d.log_prob(a), torch.log_softmax(pano, -1).gather(1, a.pano_index[:, None])[:, 0])


def test_theta_and_env_action_dicts():
    a = _action([False, False, True], [0, 11, 0], [0.1, 0.2, 0.0], [1.0, 2.0, 0.0])
    theta = a.theta
    torch.testing.assert_close(theta, torch.tensor([0.1, 11 * math.pi / 6 + 0.2 - 2 * math.pi, 0.0]))
    dicts = a.to_dicts()
    assert dicts[2] == {"stop": True, "r": 0.0, "theta": 0.0, "frame": -1, "offset": 0.0}
    assert dicts[1]["frame"] == 11 and dicts[1]["r"] == pytest.approx(2.0)


def test_wrong_pano_size_raises():
    with pytest.raises(ValueError, match="13"):
        WaypointDistribution(torch.randn(2, 12), FixedValue(0.0, (2, 12), "cpu", torch.float32), FixedValue(0.25, (2, 12), "cpu", torch.float32))
