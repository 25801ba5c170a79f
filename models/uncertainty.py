"""How wrong the planners' current may be: the belief's error model as one object.

The planners never see the true current. They see either

- a **measurement** (no ``[forecast]``): after each current update the true
  field measured at that time ``t_f`` with a gain and a bias error,
  ``B(p) = s * C(p, t_f) + b`` with ``s = 1 + N(0, gain_sigma^2)`` and ``b``
  ``N(0, bias_sigma_m_s^2)`` per horizontal axis, held until the next update
  (:class:`models.ocean.FrozenField`); meanwhile the true field keeps evolving
  (the Lamb field's eq. 7 random walk);
- a **forecast** (``[forecast]``): a field given in advance, wrong by a gain
  ``g = 1 + N(0, forecast_gain_sigma^2)`` and a bias ``N(0,
  forecast_bias_sigma_m_s^2)`` per horizontal axis, a Lamb forecast also by
  the evolution it did not foresee;
- a **file ensemble** (a NetCDF forecast with K members): the K member fields
  themselves.

:class:`Uncertainty` holds those parameters and draws K plausible truths of
the current (:meth:`Uncertainty.members_of`, an :class:`Ensemble`),
deterministically from its seed and a stream number: for a measurement,
``(B - b_k) / s_k`` with ``s_k``, ``b_k`` drawn as above, its Lamb vortices
continuing from ``t_f`` along a random walk of their own
(:meth:`models.ocean.LambVortexField.continued`: the vehicle knows the law,
not the realisation) and never faster than the law's peak-speed cap; for a
forecast, ``g_k F + beta_k`` (continued likewise); for a file ensemble, its
members. The gain errors are stratified over the K members (one in each of K
equal-probability slices), and each member carries its gain's quantile: the
gain is the error that skews the times (a strong adverse current slows the
vehicle far more than a weak one speeds it), so the risk estimate integrates
it over its known law (:mod:`mission.risk`). For a measurement that law is
bounded where the measured map says it must end (:meth:`Uncertainty.gain_z_max`):
one gain for the whole field, and no vortex of a capped Lamb field is ever
faster than its cap, so the truth is at most cap / (the measured map's
strongest vortex peak) times the map; the normal's probability beyond the
bound is taken at the bound. The simulated world draws its
measurement error with the same object (:meth:`Uncertainty.measure`), so the
model the planners price risk with is the model the world runs.

``path_sigma`` is the one error that is not the current's: a flown leg's time
against the estimate timed along the edge's polyline in the same current
(LOP-P's path turns, goes round obstacles, is not the polyline), as a share of
the leg's time, independent from leg to leg. The obstacles' own uncertainty
(each obstacle's sigma, growing as it drifts) lives in the obstacles' belief
(:class:`models.obstacles.Obstacles`) and is kept clear by the planners'
verdict at ``k_sigma`` sigma; its effect on time (detours) is in
``path_sigma``.

Members are ordinary :class:`models.ocean.CurrentField` objects that the
compiled travel-time law evaluates (sums of Lamb, uniform, shear, gridded and
frozen terms).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from models.ocean import (
    LAMB_PEAK_FACTOR,
    CurrentField,
    FrozenField,
    GriddedCurrent,
    LambVortexField,
    ShearCurrent,
    SumField,
    TidalCurrent,
    UniformCurrent,
)

__all__ = ["Uncertainty", "Ensemble", "affine", "continued", "DEFAULT_MEMBERS", "MODES"]

#: members drawn when the scenario does not say (TOM-P's per-plan CPU goal holds with 32)
DEFAULT_MEMBERS = 32
#: what the planners' current is: a measurement of the truth, a forecast, or a file ensemble
MODES = ("measurement", "forecast", "ensemble")
#: a drawn gain is kept at least this (a gain error of -100 % would be no current at all)
_MIN_GAIN = 0.2


def affine(field: CurrentField, gain: float, bias=(0.0, 0.0, 0.0), within_cap: bool = False) -> CurrentField:
    """``gain * field + bias`` (bias (3,) m/s) as a field the compiled law
    evaluates, exactly at every point and time; ``within_cap``: Lamb parts
    keep their law's peak-speed cap (:meth:`models.ocean.LambVortexField.scaled`)."""
    b = np.zeros(3)
    b[:len(bias)] = np.asarray(bias, float)
    g = float(gain)
    if isinstance(field, UniformCurrent):
        return UniformCurrent(g * field.u + b[0], g * field.v + b[1], g * field.w + b[2])
    if isinstance(field, TidalCurrent):  # (issue 28's tide: its mean, amplitude and bias scale alike)
        tide = TidalCurrent(g * field.u + b[0], g * field.v + b[1], g * field.amplitude_u, g * field.amplitude_v,
                            field.period_s, field.phase_s)
        return tide if b[2] == 0 else SumField((tide, UniformCurrent(0.0, 0.0, b[2])))
    if isinstance(field, FrozenField):
        return FrozenField(field.base, field.t_freeze, g * field.scale, tuple(g * np.asarray(field.bias, float) + b))
    if isinstance(field, LambVortexField):
        core = field.scaled(g, within_cap)
    elif isinstance(field, ShearCurrent):
        core = ShearCurrent(g * field.a)
    elif isinstance(field, GriddedCurrent):
        core = GriddedCurrent(field.t, field.z, field.y, field.x, g * field.u, g * field.v, g * field.w,
                              source=field.source)
    elif isinstance(field, SumField):
        core = SumField(tuple(affine(f, g, within_cap=within_cap) for f in field.fields))
    else:
        raise TypeError(f"affine: no exact form for a {type(field).__name__}")
    return core if not b.any() else SumField((core, UniformCurrent(*b)))


def continued(field: CurrentField, t: float, walk_seed: int, freeze_others: bool = False) -> CurrentField:
    """Another realisation of ``field``'s evolution after time t (s): each
    evolving Lamb part continues along a random walk of its own drawn from
    ``walk_seed`` (:meth:`models.ocean.LambVortexField.continued`); parts
    without a known law of evolution (uniform, shear, gridded, frozen) stay
    as they are, or, with ``freeze_others``, as they were at t (a measured
    truth: its later changes are not known, only the Lamb law is)."""
    if isinstance(field, LambVortexField):
        return field.continued(t, walk_seed)
    if isinstance(field, SumField):
        seeds = np.random.SeedSequence([int(walk_seed), 3]).generate_state(len(field.fields))
        return SumField(tuple(continued(f, t, int(s), freeze_others) for f, s in zip(field.fields, seeds)))
    if freeze_others and not field.steady:
        return FrozenField(field, float(t))
    return field


@dataclass(frozen=True)
class Uncertainty:
    """The belief's error model (see the module docstring).

    members : K, the number of plausible truths drawn (``ensemble``: its size).
    gain_sigma : measurement: standard deviation of the relative gain error.
    bias_sigma_m_s : measurement: standard deviation of the bias per horizontal axis, m/s.
    forecast_gain_sigma, forecast_bias_sigma_m_s : the same for a forecast.
    evolve : members continue the Lamb law's random walk after the measurement
        or forecast time (False: the field as believed, only gain and bias wrong).
    path_sigma : a flown leg's relative time error against its estimate in the
        same current, independent per leg (dimensionless).
    mode : one of :data:`MODES`.
    ensemble : the member fields of a file ensemble (mode ``ensemble``).
    seed : root seed of the draws.
    """

    members: int = DEFAULT_MEMBERS
    gain_sigma: float = 0.1
    bias_sigma_m_s: float = 0.02
    forecast_gain_sigma: float = 0.2
    forecast_bias_sigma_m_s: float = 0.1
    evolve: bool = True
    path_sigma: float = 0.03
    mode: str = "measurement"
    ensemble: tuple = ()
    seed: int = 0

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"uncertainty mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.mode == "ensemble":
            if not self.ensemble:
                raise ValueError("an ensemble uncertainty needs its member fields")
            object.__setattr__(self, "ensemble", tuple(self.ensemble))
            object.__setattr__(self, "members", len(self.ensemble))
        if int(self.members) < 2:
            raise ValueError("uncertainty needs at least 2 members")
        for name in ("gain_sigma", "bias_sigma_m_s", "forecast_gain_sigma", "forecast_bias_sigma_m_s", "path_sigma"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"uncertainty {name} must be a finite number >= 0, got {v}")

    # ------------------------------------------------------------------ construction
    @classmethod
    def for_measurement(cls, noise: float, **kw) -> "Uncertainty":
        """The measurement model of the simulated world with relative error
        ``noise`` (``mission.observation_noise``): gain sigma ``noise``, bias
        sigma ``0.2 * noise`` m/s per axis."""
        return cls(gain_sigma=float(noise), bias_sigma_m_s=0.2 * float(noise), mode="measurement", **kw)

    @classmethod
    def for_ensemble(cls, fields, **kw) -> "Uncertainty":
        """A file ensemble: its K member fields are the K plausible truths."""
        return cls(mode="ensemble", ensemble=tuple(fields), **kw)

    def describe(self) -> dict:
        """The parameters, JSON-able (the mission record's ``uncertainty``)."""
        d = {"mode": self.mode, "members": int(self.members), "path_sigma": self.path_sigma, "seed": self.seed}
        if self.mode == "measurement":
            d.update(gain_sigma=self.gain_sigma, bias_sigma_m_s=self.bias_sigma_m_s, evolve=self.evolve)
        elif self.mode == "forecast":
            d.update(gain_sigma=self.forecast_gain_sigma, bias_sigma_m_s=self.forecast_bias_sigma_m_s,
                     evolve=self.evolve)
        return d

    # ------------------------------------------------------------------ the world's side
    def measure(self, truth: CurrentField, t: float, rng: np.random.Generator) -> FrozenField:
        """The planners' current after an update at time t (s): the truth
        measured with this model's gain and bias error, drawn from ``rng``."""
        if self.gain_sigma <= 0 and self.bias_sigma_m_s <= 0:
            return FrozenField(truth, float(t))
        scale = 1.0 + rng.normal(0.0, self.gain_sigma)
        bias = tuple(rng.normal(0.0, self.bias_sigma_m_s, 2)) + (0.0,)
        return FrozenField(truth, float(t), scale, bias)

    # ------------------------------------------------------------------ the planners' side
    def _draws(self, stream: int, bias_sigma: float, z_max: float = math.inf):
        """K (gain quantile z, bias (2,), walk seed) draws of one stream: the
        gain quantiles stratified (one in each of K equal-probability slices
        of the standard normal, in random order: a small ensemble covers the
        gain's range evenly; a draw above ``z_max`` is taken at ``z_max``, the
        strongest truth the map allows), the rest at random."""
        rng = np.random.default_rng(np.random.SeedSequence([int(self.seed), 23, int(stream)]))
        K = int(self.members)
        z = np.minimum(stats.norm.ppf((rng.permutation(K) + rng.uniform(0.0, 1.0, K)) / K), z_max)
        biases = rng.normal(0.0, bias_sigma, (K, 2))
        walks = rng.integers(0, 2**62, K)
        return z, biases, walks

    def gain_sigma_of(self, belief) -> float:
        """The gain error's standard deviation for this belief (0 for a file ensemble)."""
        if self.mode == "ensemble":
            return 0.0
        return self.gain_sigma if self._measured(belief) else self.forecast_gain_sigma

    def _measured(self, belief) -> bool:
        return self.mode == "measurement" and isinstance(belief, FrozenField)

    def gain_z_max(self, belief) -> float:
        """The largest gain quantile z a truth consistent with the measured
        map ``belief`` can have (inf: no bound). The world measures the whole
        field with one gain ``s = 1 - gain_sigma z`` (:meth:`measure`), and
        no vortex of a Lamb field with a peak-speed cap is ever faster than
        it (its random walk clips every step; between steps strength and
        radius blend linearly, so the peak stays under the cap): a measured
        vortex of peak ``p`` means ``s >= p / cap``, for every vortex at
        once. So ``s >= s_min``, the largest measured peak over its cap, and
        ``z <= (1 - s_min) / gain_sigma`` (kept at least -6: a measurement
        more than 6 sigma too strong is not drawn). The gain's law above the
        bound is taken at the bound (not renormalised below it): the walk's
        clip holds vortices at the cap, so a truth exactly as strong as the
        map allows is common (the world's own gains, 2700 measurements of
        fresh stress worlds: 1.0 % above the 0.999 quantile of the law
        renormalised below the bound, none above the bound)."""
        if not self._measured(belief) or self.gain_sigma <= 0:
            return math.inf
        s_min = abs(float(belief.scale)) * _peak_over_cap(belief.base, float(belief.t_freeze))
        if s_min <= 0:
            return math.inf
        return max((1.0 - s_min) / self.gain_sigma, -6.0)

    def members_of(self, belief: CurrentField, t: float, stream: int = 0) -> "Ensemble":
        """K plausible truths given the planners' current ``belief`` at time
        t (s), the same for the same (seed, stream). A measurement belief
        must be the :class:`FrozenField` the world made (:meth:`measure`);
        any other belief is treated as a forecast."""
        if self.mode == "ensemble":
            return Ensemble(self.ensemble, None, self, belief)
        measured = self._measured(belief)
        z_max = self.gain_z_max(belief)
        z, biases, walks = self._draws(stream, self.bias_sigma_m_s if measured else self.forecast_bias_sigma_m_s,
                                       z_max)
        ens = Ensemble((), z, self, belief, z_max)
        out = []
        for z_k, b_k, w in zip(z, biases, walks):
            m = ens.multiplier(z_k)
            if measured:
                # B = s C + b, so a truth consistent with B is (B - b_k) / s_k = m (B - b_k): the measured gain s
                # and bias b are what B is made of, not knowledge of the errors
                base = continued(belief.base, belief.t_freeze, int(w), freeze_others=True) if self.evolve else \
                    FrozenField(belief.base, belief.t_freeze)
                out.append(affine(base, float(belief.scale) * m, m * (np.asarray(belief.bias, float)
                                                                      - np.r_[b_k, 0.0]), within_cap=True))
            else:
                out.append(affine(continued(belief, t, int(w)) if self.evolve else belief, m, np.r_[b_k, 0.0],
                                  within_cap=True))
        return Ensemble(tuple(out), z, self, belief, z_max)

    def current_error_m_s(self, belief: CurrentField, x_range, y_range, z_range, t_range=(0.0, 0.0),
                          n: int = 60) -> float:
        """One standard deviation (m/s) of the believed current's error along
        a track anywhere in the box ``x_range`` x ``y_range`` x ``z_range`` (m)
        over the times ``t_range`` (s): the corner margin's scale (LOP-P's
        :attr:`planners.problems.PathProblem.current_error_m_s`, judged at
        k_sigma of it). A measurement or a forecast is wrong by a gain and a
        bias per horizontal axis, so along a track by ``(s - 1) c + b``, of
        standard deviation ``hypot(gain_sigma |c|, bias_sigma)``, taken where
        the believed current ``|c|`` is strongest (its largest speed on an
        ``n`` x ``n`` grid over the box at a few times,
        :meth:`models.ocean.CurrentField.max_speed`). A file ensemble: the
        largest root-mean-square distance of its members from the belief on
        that grid (per horizontal axis). The Lamb law's evolution after the
        measurement is not in it (k_sigma of this covers the runs measured
        in docs/measurements.md)."""
        if belief.steady:
            t_range = (t_range[0], t_range[0])
        if self.mode == "ensemble":
            xs, ys = np.linspace(*x_range, n), np.linspace(*y_range, n)
            X, Y = np.meshgrid(xs, ys)
            worst = 0.0
            for z in np.unique(np.asarray(z_range, float)):
                pts = np.stack([X, Y, np.full_like(X, z)], axis=-1).reshape(-1, 3)
                for t in np.unique(np.linspace(*t_range, 3)):
                    b = np.asarray(belief.velocity(pts, t), float)[:, :2]
                    d2 = sum(np.sum((np.asarray(f.velocity(pts, t), float)[:, :2] - b) ** 2, axis=-1)
                             for f in self.ensemble) / len(self.ensemble)
                    worst = max(worst, float(np.sqrt(0.5 * np.nanmax(d2))))
            return worst
        gain, bias = ((self.gain_sigma, self.bias_sigma_m_s) if self.mode == "measurement" else
                      (self.forecast_gain_sigma, self.forecast_bias_sigma_m_s))
        c_max = float(belief.max_speed(tuple(x_range), tuple(y_range), tuple(np.atleast_1d(z_range)),
                                       tuple(t_range), n=n)) if gain > 0 else 0.0
        return float(math.hypot(gain * c_max if math.isfinite(c_max) else 0.0, bias))


def _peak_over_cap(field: CurrentField, t: float) -> float:
    """The largest ratio of a vortex's peak speed at time t (s; top layer) to
    its field's peak-speed cap, over the Lamb parts of ``field`` with a
    finite cap (0 when there are none)."""
    if isinstance(field, SumField):
        return max((_peak_over_cap(f, t) for f in field.fields), default=0.0)
    if not isinstance(field, LambVortexField) or not math.isfinite(field.peak_speed_cap) or \
            field.peak_speed_cap <= 0 or len(field.radii) == 0:
        return 0.0
    _, _, g, r = field.parameters(np.array([float(t)]), np.array([float(field.layer_depths[0])]))[..., 0]
    peaks = LAMB_PEAK_FACTOR * np.abs(g) / (2.0 * math.pi * r)
    return float(peaks.max() / field.peak_speed_cap)


@dataclass(frozen=True)
class Ensemble:
    """K plausible truths of the current (:meth:`Uncertainty.members_of`).

    fields : the K member fields.
    gain_z : (K,) each member's gain error as a standard-normal quantile
        (larger: a stronger current than believed); None for a file ensemble.
    model : the :class:`Uncertainty` that drew them.  belief : the planners' current.
    gain_z_max : the largest gain quantile a truth can have
        (:meth:`Uncertainty.gain_z_max`): the gain's law is the standard
        normal below it, with the rest of its probability at it (inf: no bound).
    """

    fields: tuple
    gain_z: np.ndarray | None
    model: Uncertainty
    belief: CurrentField
    gain_z_max: float = math.inf

    def __len__(self) -> int:
        return len(self.fields)

    @property
    def gain_sigma(self) -> float:
        return 0.0 if self.gain_z is None else self.model.gain_sigma_of(self.belief)

    def multiplier(self, z) -> np.ndarray | float:
        """The factor on the believed current of gain quantile(s) z: a map
        measured with gain ``s = 1 - sigma z`` means a truth ``1 / s`` times
        the map; a forecast with gain error ``g = 1 + sigma z`` means a truth
        g times the forecast. Gains are kept at least 0.2."""
        sig = self.gain_sigma
        z = np.asarray(z, float)
        if self.model._measured(self.belief):
            out = 1.0 / np.maximum(1.0 - sig * z, _MIN_GAIN)
        else:
            out = np.maximum(1.0 + sig * z, _MIN_GAIN)
        return float(out) if out.ndim == 0 else out

    def at_gain(self, z: float) -> CurrentField:
        """The believed current at gain quantile z and no other error (Lamb
        parts within their cap): the members' gain curve."""
        m = self.multiplier(z)
        B = self.belief
        if self.model._measured(B):
            return FrozenField(affine(B.base, float(B.scale) * m, within_cap=True), B.t_freeze, 1.0,
                               tuple(m * np.asarray(B.bias, float)))
        return affine(B, m, within_cap=True)
