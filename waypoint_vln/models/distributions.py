"""Action distributions of the waypoint policy, all behind one interface.

Every per-component distribution offers `sample(generator)`, `mode()`, `log_prob(x)`,
`entropy()`, `mean` and `at(index)` (select one entry of the last batch dimension, used to pick
the chosen frame's head out of the 12 per-frame heads). `WaypointDistribution` composes the
Pano (12 frames + STOP) categorical with a per-frame Offset head (radians) and a per-frame
Distance head (metres):

    log p(action) = log Pano(k) + [k != STOP] * (log Offset_k(offset) + log Dist_k(r)).

`TruncatedNormal` is computed in float64 log space (log-ndtr differences, an inverse of log-ndtr
for the far tails), so it stays finite and accurate for tiny sigma and for means far outside the
bounds; its results are cast back to the dtype of `loc`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import torch
from torch import Tensor

from waypoint_vln.geometry import FRAME_SPACING_RAD, NUM_FRAMES, wrap_angle

STOP_INDEX = NUM_FRAMES
"""Index of the STOP entry in the Pano logits (after the 12 frame entries)."""

_LOG_2 = math.log(2.0)
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_HALF_LOG_2PI_E = 0.5 * math.log(2.0 * math.pi * math.e)


def _log1mexp(d: Tensor) -> Tensor:
    """log(1 - exp(d)) for d <= 0, accurate near 0 and for very negative d."""
    near_zero = d > -_LOG_2
    safe_near = torch.where(near_zero, d, torch.full_like(d, -1.0))
    safe_far = torch.where(near_zero, torch.full_like(d, -1.0), d)
    return torch.where(near_zero, torch.log(-torch.expm1(safe_near)), torch.log1p(-torch.exp(safe_far)))


def _log_gauss_mass(a: Tensor, b: Tensor) -> Tensor:
    """log(Phi(b) - Phi(a)) for a <= b (standard normal), stable in both tails.

    Each case is evaluated on sanitised inputs so that the branches not taken can neither
    produce nor back-propagate NaN.
    """
    left = b <= 0  # both bounds in the left tail: difference of log-cdfs
    right = a > 0  # both in the right tail: use symmetry Phi(b) - Phi(a) = Phi(-a) - Phi(-b)
    central = ~(left | right)

    a_l = torch.where(left, a, torch.full_like(a, -1.0))
    b_l = torch.where(left, b, torch.zeros_like(b))
    lb = torch.special.log_ndtr(b_l)
    mass_left = lb + _log1mexp(torch.special.log_ndtr(a_l) - lb)

    a_r = torch.where(right, a, torch.zeros_like(a))
    b_r = torch.where(right, b, torch.ones_like(b))
    la = torch.special.log_ndtr(-a_r)
    mass_right = la + _log1mexp(torch.special.log_ndtr(-b_r) - la)

    a_c = torch.where(central, a, torch.full_like(a, -1.0))
    b_c = torch.where(central, b, torch.ones_like(b))
    mass_central = torch.log1p(-torch.special.ndtr(a_c) - torch.special.ndtr(-b_c))

    return torch.where(left, mass_left, torch.where(right, mass_right, mass_central))


def _log_normal_pdf(x: Tensor) -> Tensor:
    return -0.5 * x * x - _HALF_LOG_2PI


def _ndtri_exp(y: Tensor) -> Tensor:
    """Inverse of log_ndtr: the x with log(Phi(x)) = y, for y <= 0 (float64)."""
    y = torch.clamp(y, max=0.0)
    upper = y > -_LOG_2  # Phi(x) > 0.5: invert the complement for precision
    deep = y < -600.0  # exp(y) would lose precision / underflow: asymptotic start + Newton
    mid = ~(upper | deep)
    x_upper = -torch.special.ndtri(-torch.expm1(torch.where(upper, y, torch.full_like(y, -1.0))))
    x_mid = torch.special.ndtri(torch.exp(torch.where(mid, y, torch.full_like(y, -1.0))))
    if bool(deep.any()):  # rare (|x| > ~34): skip the iterations otherwise
        y_deep = torch.where(deep, y, torch.full_like(y, -700.0))
        t = torch.sqrt(-2.0 * y_deep)
        for _ in range(3):  # t^2 = -2y - 2 log t - log(2 pi), from log Phi(-t) ~ -t^2/2 - log t - log sqrt(2 pi)
            t = torch.sqrt(-2.0 * y_deep - 2.0 * torch.log(t) - 2.0 * _HALF_LOG_2PI)
        x_deep = -t
        for _ in range(3):  # Newton on log_ndtr(x) - y; d/dx log_ndtr = pdf / cdf
            log_cdf = torch.special.log_ndtr(x_deep)
            x_deep = x_deep - (log_cdf - y_deep) / torch.exp(_log_normal_pdf(x_deep) - log_cdf)
    else:
        x_deep = torch.zeros_like(y)
    return torch.where(upper, x_upper, torch.where(deep, x_deep, x_mid))


FAR_TAIL = 400.0
"""Beyond this many standard deviations (both bounds on one side of loc) the truncated normal is
evaluated as its limit, a truncated exponential with rate = the nearer bound's distance (in
standard deviations), because the closed forms cancel catastrophically there. The limit's
error is about 6 / FAR_TAIL^2 ~ 4e-5 relative (variance) at the switch and shrinks beyond it."""


class TruncatedNormal:
    """Normal(loc, scale) restricted to [low, high] (finite bounds, scale > 0).

    Arguments broadcast against each other. Sampling is by inverse CDF; `mode()` is `loc`
    clamped into the bounds. Statistics match `scipy.stats.truncnorm(a, b, loc, scale)` with
    a = (low - loc) / scale, b = (high - loc) / scale, where scipy itself is accurate.
    """

    def __init__(self, loc: Tensor, scale: Tensor, low: Tensor | float, high: Tensor | float, validate: bool = True):
        loc = torch.as_tensor(loc)
        self.dtype = loc.dtype if loc.is_floating_point() else torch.get_default_dtype()
        loc, scale, low, high = torch.broadcast_tensors(
            *(torch.as_tensor(t, dtype=self.dtype, device=loc.device) for t in (loc, scale, low, high))
        )
        self.loc, self.scale, self.low, self.high = loc, scale, low, high
        if not validate:  # parameters taken from an already validated distribution
            return
        if not bool(torch.all(scale > 0)):
            raise ValueError("TruncatedNormal: scale must be > 0 everywhere")
        if not bool(torch.all(torch.isfinite(low) & torch.isfinite(high) & (low < high))):
            raise ValueError("TruncatedNormal: bounds must be finite with low < high")

    # Derived float64 quantities, computed on first use (a sample or a log-prob needs only some).
    @cached_property
    def _loc(self) -> Tensor:
        return self.loc.double()

    @cached_property
    def _scale(self) -> Tensor:
        return self.scale.double()

    @cached_property
    def _low(self) -> Tensor:
        return self.low.double()

    @cached_property
    def _high(self) -> Tensor:
        return self.high.double()

    @cached_property
    def _alpha(self) -> Tensor:
        return (self._low - self._loc) / self._scale

    @cached_property
    def _beta(self) -> Tensor:
        return (self._high - self._loc) / self._scale

    @cached_property
    def _log_z(self) -> Tensor:
        return _log_gauss_mass(self._alpha, self._beta)

    @cached_property
    def _far(self) -> Tensor:
        """Far-tail regime: an exponential with rate `_rate` from the nearer bound inwards."""
        return (self._alpha > FAR_TAIL) | (self._beta < -FAR_TAIL)

    @cached_property
    def _right(self) -> Tensor:
        """The nearer bound is `low` (mass piles up just above it)."""
        return self._alpha > 0

    @cached_property
    def _rate(self) -> Tensor:
        a, b = self._alpha, self._beta
        return torch.where(self._far, torch.where(self._right, a, -b), torch.ones_like(a))

    @cached_property
    def _width(self) -> Tensor:
        return torch.where(self._far, self._beta - self._alpha, torch.ones_like(self._alpha))

    @cached_property
    def _log_mass_exp(self) -> Tensor:
        """log(1 - exp(-rate w))."""
        return _log1mexp(-self._rate * self._width)

    @property
    def batch_shape(self) -> torch.Size:
        return self._loc.shape

    def _standardize(self, x: Tensor) -> Tensor:
        return (torch.as_tensor(x, device=self._loc.device).double() - self._loc) / self._scale

    def _tail_coordinate(self, z: Tensor) -> Tensor:
        """Standardised distance of z from the nearer bound (far regime only)."""
        t = torch.where(self._right, z - self._alpha, self._beta - z)
        return torch.where(self._far, t, torch.zeros_like(t))

    def _out(self, x: Tensor) -> Tensor:
        return x.to(self.dtype)

    def log_prob(self, x: Tensor) -> Tensor:
        """Log density at x (-inf outside [low, high])."""
        xd = torch.as_tensor(x, device=self._loc.device).double()
        z = self._standardize(x)
        inside = (xd >= self._low) & (xd <= self._high)
        closed = _log_normal_pdf(z) - self._log_z
        t = self._tail_coordinate(z)
        tail = torch.log(self._rate) - self._rate * t - 0.5 * t * t - self._log_mass_exp
        value = torch.where(self._far, tail, closed) - torch.log(self._scale)
        return self._out(torch.where(inside, value, torch.full_like(value, -math.inf)))

    def cdf(self, x: Tensor) -> Tensor:
        z = torch.clamp(self._standardize(x), min=self._alpha, max=self._beta)
        return self._out(torch.exp(_log_gauss_mass(self._alpha, z) - self._log_z))

    def icdf(self, p: Tensor) -> Tensor:
        """Quantile function: the x in [low, high] with cdf(x) = p, for p in [0, 1]."""
        p = torch.as_tensor(p, device=self._loc.device).double().clamp(0.0, 1.0)
        # Phi(x) = Phi(alpha) + p Z  (accurate where x <= 0) or, by symmetry,
        # Phi(-x) = Phi(-beta) + (1 - p) Z  (accurate where x > 0).
        log_left = torch.logaddexp(torch.special.log_ndtr(self._alpha), torch.log(p) + self._log_z)
        log_right = torch.logaddexp(torch.special.log_ndtr(-self._beta), torch.log1p(-p) + self._log_z)
        left = log_left <= -_LOG_2  # Phi(x) <= 1/2, i.e. x <= 0: solve the first form
        z = _ndtri_exp(torch.where(left, log_left, log_right))
        z = torch.where(left, z, -z)
        z = torch.minimum(torch.maximum(z, self._alpha), self._beta)
        return self._out(self._loc + self._scale * z)

    def _pdf_ratios(self) -> tuple[Tensor, Tensor]:
        """phi(alpha) / Z and phi(beta) / Z (closed-form regime; finite dummies in the far one).

        In a one-sided tail these come from Mills ratios M(x) = Q(x) / phi(x) (erfcx), e.g. for
        alpha > 0: phi(alpha) / Z = 1 / (M(alpha) - M(beta) exp(-(beta^2 - alpha^2) / 2)),
        which keeps full relative precision where exp(log phi - log Z) would not.
        """
        zero = torch.zeros_like(self._alpha)
        a = torch.where(self._far, zero - 1.0, self._alpha)
        b = torch.where(self._far, zero + 1.0, self._beta)
        right, left = a > 0, b < 0
        central = ~(right | left)
        # Reflect the left tail onto the right one: (a, b) -> (-b, -a), swapping the two ratios.
        lo = torch.where(right, a, torch.where(left, -b, zero + 1.0))
        hi = torch.where(right, b, torch.where(left, -a, zero + 2.0))
        decay = torch.exp(-0.5 * (hi - lo) * (hi + lo))  # phi(hi) / phi(lo)
        mills = math.sqrt(math.pi / 2.0)
        denom = mills * (torch.special.erfcx(lo / math.sqrt(2.0)) - torch.special.erfcx(hi / math.sqrt(2.0)) * decay)
        r_near, r_far = 1.0 / denom, decay / denom
        log_z = torch.where(central, torch.where(self._far, _log_gauss_mass(a, b), self._log_z), zero)
        ca = torch.exp(_log_normal_pdf(torch.where(central, a, zero)) - log_z)
        cb = torch.exp(_log_normal_pdf(torch.where(central, b, zero)) - log_z)
        ra = torch.where(right, r_near, torch.where(left, r_far, ca))
        rb = torch.where(right, r_far, torch.where(left, r_near, cb))
        return ra, rb

    def _tail_terms(self) -> tuple[Tensor, Tensor]:
        """q = exp(-rate w) and w q / (1 - q) of the far-regime exponential."""
        rw = self._rate * self._width
        q = torch.exp(-rw)
        return q, self._width * q / -torch.expm1(-rw)

    @property
    def mean(self) -> Tensor:
        ra, rb = self._pdf_ratios()
        closed = self._loc + self._scale * (ra - rb)
        _, wq = self._tail_terms()
        t_mean = 1.0 / self._rate - wq
        tail = torch.where(self._right, self._low + self._scale * t_mean, self._high - self._scale * t_mean)
        m = torch.where(self._far, tail, closed)
        return self._out(torch.minimum(torch.maximum(m, self._low), self._high))

    @property
    def variance(self) -> Tensor:
        """Variance. Besides the far regime, the closed form also cancels for a standardised
        interval narrower than 1e-3, replaced there by a tilted uniform w^2/12 (1 - (c w)^2 / 60)
        (c the interval midpoint)."""
        a, b = self._alpha, self._beta
        ra, rb = self._pdf_ratios()
        shift = ra - rb
        closed = 1.0 + a * ra - b * rb - shift * shift
        w = b - a
        narrow = w * w / 12.0 * (1.0 - (0.5 * (a + b) * w) ** 2 / 60.0)
        q, wq = self._tail_terms()
        tail = 1.0 / self._rate**2 - wq * wq / q.clamp(min=1e-300)
        tail = torch.where(q > 0, tail, 1.0 / self._rate**2)
        v = torch.where(w < 1e-3, narrow, torch.where(self._far, tail, closed))
        # Popoviciu: a variable on an interval of width w has variance <= w^2 / 4.
        v = torch.minimum(torch.clamp(v, min=0.0), 0.25 * w * w)
        return self._out(v * self._scale**2)

    def entropy(self) -> Tensor:
        """Differential entropy (nats)."""
        ra, rb = self._pdf_ratios()
        closed = _HALF_LOG_2PI_E + self._log_z + 0.5 * (self._alpha * ra - self._beta * rb)
        _, wq = self._tail_terms()
        tail = 1.0 - torch.log(self._rate) + self._log_mass_exp - self._rate * wq
        return self._out(torch.where(self._far, tail, closed) + torch.log(self._scale))

    def sample(self, generator: torch.Generator | None = None) -> Tensor:
        """One sample per batch entry, by inverse CDF of uniforms drawn from `generator`."""
        with torch.no_grad():
            u = torch.rand(self.batch_shape, generator=generator, dtype=torch.float64, device=self._loc.device)
            return self.icdf(u)

    def mode(self) -> Tensor:
        return torch.minimum(torch.maximum(self.loc, self.low), self.high)

    def project(self, x: Tensor) -> Tensor:
        """x clamped into the support [low, high]."""
        x = torch.as_tensor(x, device=self.loc.device).to(self.dtype)
        return torch.minimum(torch.maximum(x, self.low), self.high)

    def at(self, index: Tensor) -> TruncatedNormal:
        """Select `index[n]` along the last batch dimension -> batch shape [N]."""
        idx = index.long().unsqueeze(-1)
        return TruncatedNormal(*(t.gather(-1, idx).squeeze(-1) for t in (self.loc, self.scale, self.low, self.high)), validate=False)


class BinnedCategorical:
    """Softmax over a fixed set of bin values (`values[K]`, e.g. offsets in radians).

    `log_prob(x)` and `project(x)` map x to its nearest bin, so labels need not be quantised.
    """

    def __init__(self, logits: Tensor, values: Tensor):
        if logits.shape[-1] != values.shape[-1]:
            raise ValueError(f"BinnedCategorical: {logits.shape[-1]} logits for {values.shape[-1]} bins")
        self.logits = logits
        self.values = values.to(device=logits.device, dtype=logits.dtype)
        self.log_probs = torch.log_softmax(logits, dim=-1)

    @property
    def batch_shape(self) -> torch.Size:
        return self.logits.shape[:-1]

    def index_of(self, x: Tensor) -> Tensor:
        """Index of the bin nearest to x."""
        return (torch.as_tensor(x, device=self.logits.device).unsqueeze(-1) - self.values).abs().argmin(-1)

    def log_prob(self, x: Tensor) -> Tensor:
        return self.log_probs.gather(-1, self.index_of(x).unsqueeze(-1)).squeeze(-1)

    def entropy(self) -> Tensor:
        return -(self.log_probs.exp() * self.log_probs).sum(-1)

    @property
    def mean(self) -> Tensor:
        return (self.log_probs.exp() * self.values).sum(-1)

    def sample(self, generator: torch.Generator | None = None) -> Tensor:
        with torch.no_grad():
            flat = self.log_probs.exp().reshape(-1, self.values.shape[-1])
            idx = torch.multinomial(flat, 1, generator=generator).reshape(self.batch_shape)
            return self.values[idx]

    def mode(self) -> Tensor:
        return self.values[self.logits.argmax(-1)]

    def project(self, x: Tensor) -> Tensor:
        return self.values[self.index_of(x)]

    def at(self, index: Tensor) -> BinnedCategorical:
        idx = index.long().reshape(*index.shape, 1, 1).expand(*index.shape, 1, self.logits.shape[-1])
        return BinnedCategorical(self.logits.gather(-2, idx).squeeze(-2), self.values)


class FixedValue:
    """A deterministic head (the `none` variants): always `value`; contributes log 1 = 0.

    `log_prob(x)` ignores x (the action space holds only `value`); `project(x)` returns `value`.
    """

    def __init__(self, value: float, batch_shape: torch.Size, device: torch.device, dtype: torch.dtype):
        self.value, self.batch_shape, self.device, self.dtype = value, torch.Size(batch_shape), device, dtype

    def _full(self, v: float) -> Tensor:
        return torch.full(self.batch_shape, v, device=self.device, dtype=self.dtype)

    def log_prob(self, x: Tensor) -> Tensor:
        return self._full(0.0)

    def entropy(self) -> Tensor:
        return self._full(0.0)

    @property
    def mean(self) -> Tensor:
        return self._full(self.value)

    def sample(self, generator: torch.Generator | None = None) -> Tensor:
        return self._full(self.value)

    def mode(self) -> Tensor:
        return self._full(self.value)

    def project(self, x: Tensor) -> Tensor:
        return self._full(self.value)

    def at(self, index: Tensor) -> FixedValue:
        return FixedValue(self.value, index.shape, self.device, self.dtype)


ComponentDistribution = TruncatedNormal | BinnedCategorical | FixedValue


@dataclass
class WaypointActionBatch:
    """A batch of waypoint actions as tensors (all shape [N]).

    stop: bool; frame: int64 in 0..11 (-1 where stop); offset: radians relative to the frame
    (0 where stop); distance: metres (0 where stop); theta: frame * 30 deg + offset wrapped into
    (-pi, pi] (0 where stop), the waypoint heading relative to the agent, CCW positive.
    """

    stop: Tensor
    frame: Tensor
    offset: Tensor
    distance: Tensor

    @property
    def theta(self) -> Tensor:
        theta = wrap_angle(self.frame.clamp(min=0).to(self.offset.dtype) * FRAME_SPACING_RAD + self.offset)
        return torch.where(self.stop, torch.zeros_like(theta), theta)

    @property
    def pano_index(self) -> Tensor:
        """Index into the Pano logits: the frame, or STOP_INDEX (12) where stop."""
        return torch.where(self.stop, torch.full_like(self.frame, STOP_INDEX), self.frame)

    @classmethod
    def from_pano_index(cls, pano: Tensor, offset: Tensor, distance: Tensor) -> WaypointActionBatch:
        stop = pano == STOP_INDEX
        zero = torch.zeros_like(offset)
        return cls(
            stop=stop,
            frame=torch.where(stop, torch.full_like(pano, -1), pano),
            offset=torch.where(stop, zero, offset),
            distance=torch.where(stop, zero, distance),
        )

    def to_dicts(self) -> list[dict]:
        """One dict per env with the keyword arguments of `env.actions.WaypointAction`
        (stop, r, theta, frame, offset) as Python scalars."""
        cols = [t.detach().cpu().tolist() for t in (self.stop, self.distance, self.theta, self.frame, self.offset)]
        return [dict(stop=bool(s), r=float(r), theta=float(t), frame=int(f), offset=float(o)) for s, r, t, f, o in zip(*cols, strict=True)]


class WaypointDistribution:
    """Joint distribution over (Pano frame or STOP, Offset of that frame, Distance of that frame).

    pano_logits: [N, 13] (12 frames then STOP); offset, distance: per-frame heads with batch
    shape [N, 12] (offset in radians, distance in metres).
    """

    def __init__(self, pano_logits: Tensor, offset: ComponentDistribution, distance: ComponentDistribution):
        if pano_logits.shape[-1] != NUM_FRAMES + 1:
            raise ValueError(f"WaypointDistribution: pano logits need {NUM_FRAMES + 1} entries, got {pano_logits.shape[-1]}")
        self.pano_logits = pano_logits
        self.pano_log_probs = torch.log_softmax(pano_logits, dim=-1)
        self.offset = offset
        self.distance = distance

    def _chosen(self, frame: Tensor) -> tuple[ComponentDistribution, ComponentDistribution]:
        idx = frame.clamp(min=0)
        return self.offset.at(idx), self.distance.at(idx)

    def _finish(self, pano: Tensor, offset: ComponentDistribution, distance: ComponentDistribution,
                deterministic: bool, generator: torch.Generator | None) -> WaypointActionBatch:
        if deterministic:
            off, dist = offset.mode(), distance.mode()
        else:
            off, dist = offset.sample(generator), distance.sample(generator)
        return WaypointActionBatch.from_pano_index(pano, off.detach(), dist.detach())

    def sample(self, generator: torch.Generator | None = None) -> WaypointActionBatch:
        """Sample the Pano entry, then the chosen frame's offset and distance."""
        with torch.no_grad():
            pano = torch.multinomial(self.pano_log_probs.exp(), 1, generator=generator).squeeze(-1)
        offset, distance = self._chosen(torch.where(pano == STOP_INDEX, torch.zeros_like(pano), pano))
        return self._finish(pano, offset, distance, False, generator)

    def mode(self) -> WaypointActionBatch:
        """The deterministic action: most probable Pano entry, then each head's mode."""
        pano = self.pano_logits.argmax(-1)
        offset, distance = self._chosen(torch.where(pano == STOP_INDEX, torch.zeros_like(pano), pano))
        return self._finish(pano, offset, distance, True, None)

    def log_prob_components(self, action: WaypointActionBatch) -> dict[str, Tensor]:
        """Per-component log-probabilities [N]: `pano`, `offset`, `distance` (0 where stop).

        Offset / distance values are first projected onto their head's support (continuous:
        clamped into the bounds; discrete: nearest bin; fixed: ignored), so expert labels can be
        passed unquantised; sampled actions are unchanged by the projection.
        """
        pano = self.pano_log_probs.gather(-1, action.pano_index.unsqueeze(-1)).squeeze(-1)
        offset, distance = self._chosen(action.frame)
        lp_off = offset.log_prob(offset.project(action.offset))
        lp_dist = distance.log_prob(distance.project(action.distance))
        zero = torch.zeros_like(pano)
        return {
            "pano": pano,
            "offset": torch.where(action.stop, zero, lp_off.to(pano.dtype)),
            "distance": torch.where(action.stop, zero, lp_dist.to(pano.dtype)),
        }

    def log_prob(self, action: WaypointActionBatch) -> Tensor:
        """log Pano + (not stop) * (log Offset + log Distance) of the chosen frame, [N]."""
        parts = self.log_prob_components(action)
        return parts["pano"] + parts["offset"] + parts["distance"]

    def entropy(self, action: WaypointActionBatch | None = None) -> dict[str, Tensor]:
        """Per-component entropies [N] (nats; offset / distance are differential when continuous).

        With `action`: the chosen frame's offset / distance entropy (0 where stop), the terms
        the PPO loss weights by c_o and c_d. Without: their expectation under Pano,
        sum_i Pano(i) H(head_i), so that pano + offset + distance is the joint entropy.
        """
        pano = -(self.pano_log_probs.exp() * self.pano_log_probs).sum(-1)
        if action is not None:
            offset, distance = self._chosen(action.frame)
            zero = torch.zeros_like(pano)
            return {
                "pano": pano,
                "offset": torch.where(action.stop, zero, offset.entropy().to(pano.dtype)),
                "distance": torch.where(action.stop, zero, distance.entropy().to(pano.dtype)),
            }
        frame_probs = self.pano_log_probs[..., :NUM_FRAMES].exp()
        return {
            "pano": pano,
            "offset": (frame_probs * self.offset.entropy().to(pano.dtype)).sum(-1),
            "distance": (frame_probs * self.distance.entropy().to(pano.dtype)).sum(-1),
        }

    def offset_magnitude(self, action: WaypointActionBatch) -> Tensor:
        """|mean offset| (radians) of the chosen frame's Offset head, 0 where stop, [N].

        Differentiable in the network outputs: the quantity the offset regulariser (c_r)
        penalises (the released code regularised stored samples, which carry no gradient).
        """
        offset, _ = self._chosen(action.frame)
        mag = offset.mean.abs().to(self.pano_log_probs.dtype)
        return torch.where(action.stop, torch.zeros_like(mag), mag)
