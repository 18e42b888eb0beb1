"""TruncatedNormal against scipy.stats.truncnorm, mpmath (extreme cases) and Monte Carlo."""

from __future__ import annotations

import itertools
import math

import mpmath as mp
import numpy as np
import pytest
import scipy.stats as st
import torch

from waypoint_vln.models.distributions import TruncatedNormal

MUS = [-3.0, -0.5, 0.0, 0.7, 2.5]
SIGMAS = [0.05, 0.3, 1.0, 5.0]
BOUNDS = [(-1.0, 1.0), (0.25, 4.0), (-0.2618, 0.2618)]


def _tn(mu, sigma, lo, hi, dtype=torch.float64):
    return TruncatedNormal(torch.tensor(mu, dtype=dtype), torch.tensor(sigma, dtype=dtype), lo, hi)


def _standard_distance(mu, sigma, bounds):
    """How many sigmas the mean lies outside the bounds (0 inside)."""
    lo, hi = bounds
    return max(lo - mu, mu - hi, 0.0) / sigma


GRID = list(itertools.product(MUS, SIGMAS, BOUNDS))
# scipy's truncnorm loses accuracy (or returns nan) once the mean is far outside the bounds;
# those grid points are checked against mpmath instead (test_stable_for_...).
SCIPY_GRID = [g for g in GRID if _standard_distance(*g) <= 8.0]
FAR_GRID = [(mu, sigma, lo, hi) for mu, sigma, (lo, hi) in GRID if _standard_distance(mu, sigma, (lo, hi)) > 8.0]


@pytest.mark.parametrize("mu,sigma,bounds", SCIPY_GRID)
def test_matches_scipy_on_grid(mu, sigma, bounds):
    lo, hi = bounds
    ref = st.truncnorm((lo - mu) / sigma, (hi - mu) / sigma, loc=mu, scale=sigma)
    d = _tn(mu, sigma, lo, hi)
    xs = np.linspace(lo, hi, 9)
    ps = np.array([0.0, 1e-6, 0.1, 0.37, 0.5, 0.9, 1 - 1e-6, 1.0])
    logpdf = ref.logpdf(xs)
    finite = logpdf > -700  # scipy's own accuracy limit
    np.testing.assert_allclose(d.log_prob(torch.tensor(xs)).numpy()[finite], logpdf[finite], rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(d.cdf(torch.tensor(xs)).numpy(), ref.cdf(xs), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(d.icdf(torch.tensor(ps)).numpy(), ref.ppf(ps), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(d.mean.item(), ref.mean(), rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(d.variance.item(), ref.var(), rtol=1e-5, atol=1e-12)
    # scipy's entropy loses ~1e-5 relative once a bound is several sigma out; mpmath is exact.
    np.testing.assert_allclose(d.entropy().item(), ref.entropy(), rtol=1e-4, atol=1e-6)
    mean, var, ent, _ = _mp_reference(mu, sigma, lo, hi)
    np.testing.assert_allclose([d.mean.item(), d.variance.item(), d.entropy().item()], [mean, var, ent], rtol=1e-8, atol=1e-12)


def test_outside_bounds_has_zero_density():
    d = _tn(0.0, 1.0, -1.0, 1.0)
    lp = d.log_prob(torch.tensor([-1.0001, 1.0001, 0.0]))
    assert torch.isinf(lp[:2]).all() and (lp[:2] < 0).all() and torch.isfinite(lp[2])


def _mp_reference(mu, sigma, lo, hi):
    """Mean, variance, entropy and log-density at the bounds' midpoint, at 120 digits."""
    with mp.workdps(120):
        mu, sigma, lo, hi = (mp.mpf(v) for v in (mu, sigma, lo, hi))
        a, b = (lo - mu) / sigma, (hi - mu) / sigma
        z = mp.ncdf(-a) - mp.ncdf(-b) if a > 0 else mp.ncdf(b) - mp.ncdf(a)
        pa, pb = mp.npdf(a), mp.npdf(b)
        m = (pa - pb) / z
        var = (1 + (a * pa - b * pb) / z - m**2) * sigma**2
        ent = mp.log(mp.sqrt(2 * mp.pi * mp.e) * sigma * z) + (a * pa - b * pb) / (2 * z)
        x = (lo + hi) / 2
        logpdf = -((x - mu) / sigma) ** 2 / 2 - mp.log(sigma * mp.sqrt(2 * mp.pi) * z)
        return float(mu + sigma * m), float(var), float(ent), float(logpdf)


EXTREME = [
    (-50.0, 0.1, 0.25, 4.0),  # mean 500 sigma below the bounds
    (30.0, 0.1, -0.2618, 0.2618),  # 300 sigma above
    (0.7, 0.001, -0.2618, 0.2618),  # tiny sigma, mean outside
    (1.0, 1e-6, 0.25, 4.0),  # tiny sigma, mean inside
    (-1e4, 1e-3, -1.0, 1.0),  # absurdly far: 1e7 sigma
    (0.0, 1e3, -0.2618, 0.2618),  # huge sigma: nearly uniform
]


@pytest.mark.parametrize("mu,sigma,lo,hi", EXTREME + FAR_GRID)
def test_stable_for_tiny_sigma_and_far_means(mu, sigma, lo, hi):
    d = _tn(mu, sigma, lo, hi)
    mean, var, ent, logpdf = _mp_reference(mu, sigma, lo, hi)
    assert lo <= d.mean.item() <= hi
    np.testing.assert_allclose(d.mean.item(), mean, rtol=1e-9, atol=1e-9 * (hi - lo))
    np.testing.assert_allclose(d.variance.item(), var, rtol=1e-4)
    np.testing.assert_allclose(d.entropy().item(), ent, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(d.log_prob(torch.tensor((lo + hi) / 2)).item(), logpdf, rtol=1e-6, atol=1e-4)
    samples = d.sample(torch.Generator().manual_seed(0))
    assert lo <= samples.item() <= hi


def test_gradients_finite_in_extreme_regimes():
    loc = torch.tensor([-50.0, 30.0, 0.7, 1.0, 0.0, 0.1], dtype=torch.float64, requires_grad=True)
    scale = torch.tensor([0.1, 0.1, 0.001, 1e-6, 1e3, 0.3], dtype=torch.float64, requires_grad=True)
    d = TruncatedNormal(loc, scale, -0.2618, 0.2618)
    x = torch.full((6,), 0.2, dtype=torch.float64)
    (d.log_prob(x).sum() + d.entropy().sum() + d.mean.sum()).backward()
    assert torch.isfinite(loc.grad).all() and torch.isfinite(scale.grad).all()


def test_icdf_inverts_cdf():
    d = TruncatedNormal(torch.tensor([0.3, -2.0, 5.0], dtype=torch.float64), torch.tensor([0.2, 0.5, 1.0]), 0.25, 4.0)
    x = torch.tensor([0.3, 1.0, 3.9], dtype=torch.float64)
    np.testing.assert_allclose(d.icdf(d.cdf(x)).numpy(), x.numpy(), rtol=1e-9)


def test_monte_carlo_moments_and_entropy():
    loc = torch.tensor([0.0, 0.2, -0.5, 3.0])
    scale = torch.tensor([0.1, 0.3, 0.05, 2.0])
    d = TruncatedNormal(loc.expand(50_000, 4), scale.expand(50_000, 4), torch.tensor([-0.26, -0.26, -0.26, 0.25]),
                        torch.tensor([0.26, 0.26, 0.26, 4.0]))
    x = d.sample(torch.Generator().manual_seed(3)).double()
    assert x.dtype == torch.float64 and ((x >= d.low) & (x <= d.high)).all()
    n = x.shape[0]
    mean, var = d.mean[0].double(), d.variance[0].double()
    se_mean = (var / n).sqrt()
    assert ((x.mean(0) - mean).abs() < 5 * se_mean).all()
    assert ((x.var(0) - var).abs() / var < 0.05).all()
    mc_entropy = -d.log_prob(x).double().mean(0)
    assert ((mc_entropy - d.entropy()[0].double()).abs() < 0.03).all()


def test_float32_in_float32_out_and_mode():
    d = TruncatedNormal(torch.tensor([0.5, 5.0, -3.0]), torch.tensor([1.0, 1.0, 1.0]), 0.25, 4.0)
    assert d.log_prob(torch.tensor([1.0, 1.0, 1.0])).dtype == torch.float32
    assert d.entropy().dtype == torch.float32 and d.sample().dtype == torch.float32
    torch.testing.assert_close(d.mode(), torch.tensor([0.5, 4.0, 0.25]))


@pytest.mark.parametrize("scale,lo,hi", [(0.0, 0.0, 1.0), (-1.0, 0.0, 1.0), (1.0, 1.0, 1.0), (1.0, 0.0, math.inf)])
def test_invalid_parameters_raise(scale, lo, hi):
    with pytest.raises(ValueError):
        TruncatedNormal(torch.tensor(0.0), torch.tensor(scale), lo, hi)


def _mp_cdf(z, a, b):
    """Standard truncated-normal cdf at z on [a, b] (mpmath), mirrored in the right tail."""
    if a > 0:
        return (mp.ncdf(-a) - mp.ncdf(-z)) / (mp.ncdf(-a) - mp.ncdf(-b))
    return (mp.ncdf(z) - mp.ncdf(a)) / (mp.ncdf(b) - mp.ncdf(a))


@pytest.mark.parametrize("mu,sigma,lo,hi", EXTREME[:4])
def test_icdf_accurate_far_outside(mu, sigma, lo, hi):
    d = _tn(mu, sigma, lo, hi)
    for p in (0.01, 0.5, 0.99):
        x = d.icdf(torch.tensor(p, dtype=torch.float64)).item()
        with mp.workdps(80):
            a, b = (mp.mpf(lo) - mu) / sigma, (mp.mpf(hi) - mu) / sigma
            assert float(_mp_cdf((mp.mpf(x) - mu) / sigma, a, b)) == pytest.approx(p, rel=1e-6)
