"""Weighing the held product with the F/T sensor under the fixture: mass and CoG per stage.

The DynPick sits under the fixture, so at rest it reads the weight of everything the fixture
carries. With the empty fixture's wrench (the *baseline*, taken with the layout applied before the
product goes on) subtracted, a static reading is the product's weight alone:

    F = W u,        M = W r x u          (force-plate convention, about the sensor origin)

with ``u`` the upward vertical in the sensor frame, ``W = m g`` and ``r`` the CoG relative to the
sensor origin. So ``m = F.u / g`` and the CoG's part across the vertical is ``r_perp = u x M / W``
(with z up: ``x = -M_y / F_z``, ``y = M_x / F_z``). The part along the vertical cannot be seen;
it is taken from the product file. The cell geometry (``sensor_T_object``) carries the CoG into
the object frame, the product file's frame.

An estimate is *refused*, with a named reason (:data:`REASONS`), where the window cannot be a
static weighing:

- ``no_baseline``: no empty-fixture baseline to weigh against;
- ``too_few_samples``: fewer than ``min_samples`` finite samples;
- ``tool_active``: the arm ran an operation during the window (its own report, or a trial marker);
- ``saturated``: a sample of some axis lies at or near the end of the sensor's measuring range
  (:class:`SensorRange`, within ``saturation_margin`` of its span): beyond its range the sensor
  reads its limit, so the mean no longer measures the load (a CoG from a clipped moment is off by
  the clipped part over the weight). The range is the sensor's, given by its consumer: the
  ``ft_sensor`` node reports it in its diagnostics (``range_min``, ``range_max``, tare applied),
  which the sequencer follows and a bag records; nothing here knows a sensor model;
- ``not_stationary``: an axis spreads (standard deviation) or drifts (mean of the last third less
  the mean of the first third) beyond its threshold;
- ``tool_contact``: the wrench is not a weight: gravity has no horizontal force and no moment
  about the vertical, so a horizontal force or vertical moment beyond its threshold means
  something else (the tool) pushes on the product;
- ``no_load``: the weight is too small to locate a CoG.

Sigmas are the standard errors of the window's mean, propagated to mass and CoG with the samples'
covariance (sensor noise); the baseline's own standard error and calibration errors are not in
them. The removed component's mass is the drop between consecutive stages' estimates.

No ROS here: the sequencer (``cell_bringup``) and ``cell-identify`` (bags) call it.

Example:
    >>> import numpy as np
    >>> g = 9.81
    >>> w = np.tile([0, 0, 0.3 * g, 0.3 * g * 0.01, -0.3 * g * 0.2, 0], (50, 1))   # 0.3 kg at (0.2, 0.01)
    >>> est = estimate_payload(w, Baseline(np.zeros(6)), np.eye(4), stage=0)
    >>> round(est.mass_kg, 3), [round(v, 3) for v in est.cog_m[:2]]
    (0.3, [0.2, 0.01])
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from .errors import CellAnalysisError

NAN = float("nan")

#: every reason code an estimate can be refused with (PayloadEstimate.reason starts with one)
REASONS = ("no_baseline", "too_few_samples", "tool_active", "saturated", "not_stationary", "tool_contact",
           "no_load")
#: the fault a stage stops with when its identified mass is implausible
IMPLAUSIBLE_MASS = "implausible_mass"


class IdentificationError(CellAnalysisError):
    """Bad input to the identification (shapes, frames, thresholds)."""


@dataclass(frozen=True)
class IdentificationConfig:
    """Thresholds of a static weighing (SI units). The defaults suit the DynPick at 50 Hz, whose
    noise is about 0.02 N and 0.002 N*m: each spread limit is several times the noise, each
    consistency limit well under what the lightest operation (a 2 N pull) would show."""

    min_samples: int = 20                  # fewer finite samples: too_few_samples
    max_force_std_n: float = 0.15          # per force axis, std over the window
    max_torque_std_nm: float = 0.015       # per moment axis
    max_force_drift_n: float = 0.10        # |mean(last third) - mean(first third)| per force axis
    max_torque_drift_nm: float = 0.010     # the same per moment axis
    max_lateral_force_n: float = 0.30      # |F across the vertical|: a weight has none
    max_vertical_torque_nm: float = 0.030  # |M about the vertical|: a weight has none
    min_weight_n: float = 0.05             # lighter: no_load (no CoG from a vanishing weight)
    # a sample within this fraction of an axis's span (high - low) of either end of the sensor's
    # range is taken as saturated: 1 % is 0.1 N*m on the DynPick's +-5 N*m, 50 times its noise,
    # and keeps the window off the last percent of the ADC, where a real gauge is no longer linear
    saturation_margin: float = 0.01
    gravity_m_s2: float = 9.81

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise IdentificationError(f"identification config: {f.name} = {v!r}: must be a finite number > 0")
        if not self.saturation_margin < 0.5:
            raise IdentificationError(f"identification config: saturation_margin = {self.saturation_margin!r}: "
                                      "a fraction of the range's span, must be < 0.5")


@dataclass(frozen=True)
class Baseline:
    """The empty fixture's wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N*m, sensor frame)."""

    wrench: np.ndarray
    sample_count: int = 0
    stamp_ns: int = 0

    def __post_init__(self):
        w = np.asarray(self.wrench, float).reshape(-1)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise IdentificationError(f"baseline wrench = {self.wrench!r}: must be 6 finite numbers")
        object.__setattr__(self, "wrench", w)


_AXES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


@dataclass(frozen=True)
class SensorRange:
    """The lowest and highest wrench the F/T sensor can report, per axis ``[Fx, Fy, Fz, Mx, My,
    Mz]`` (N, N*m, sensor frame, as its stream carries them: a software tare shifts them), and
    where that came from (``source``, named in a refusal)."""

    low: np.ndarray
    high: np.ndarray
    source: str = ""

    def __post_init__(self):
        lo = np.asarray(self.low, float).reshape(-1)
        hi = np.asarray(self.high, float).reshape(-1)
        if lo.shape != (6,) or hi.shape != (6,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise IdentificationError(f"sensor range {self.source or ''}: low = {self.low!r}, high = {self.high!r}: "
                                      "each must be 6 finite numbers")
        if not np.all(hi > lo):
            axis = _AXES[int(np.argmin(hi - lo))]
            raise IdentificationError(f"sensor range {self.source or ''}: {axis}: high must exceed low "
                                      f"(low {list(lo)}, high {list(hi)})")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    @classmethod
    def from_text(cls, low: str, high: str, source: str = "") -> "SensorRange":
        """From two comma-separated lists of six numbers (the ``ft_sensor`` node's diagnostics
        values ``range_min``, ``range_max``)."""
        try:
            lo = [float(v) for v in str(low).split(",")]
            hi = [float(v) for v in str(high).split(",")]
        except ValueError:
            raise IdentificationError(f"sensor range {source}: range_min = {low!r}, range_max = {high!r}: "
                                      "expected 6 comma-separated numbers each") from None
        return cls(np.array(lo), np.array(hi), source)


def saturation(samples, sensor_range: Optional[SensorRange],
               config: IdentificationConfig = IdentificationConfig()) -> str:
    """Why ``samples`` (n x 6) are not a measurement because the sensor saturates ('' when they
    are, or when no range is given): the first axis with a sample at or within
    ``config.saturation_margin`` of the span from either end of ``sensor_range``."""
    if sensor_range is None:
        return ""
    w = _as_samples(samples)
    if not len(w):
        return ""
    margin = config.saturation_margin * (sensor_range.high - sensor_range.low)
    low_hit = w <= sensor_range.low + margin
    high_hit = w >= sensor_range.high - margin
    for i, name in enumerate(_AXES):
        unit = "N" if i < 3 else "N*m"
        for hit, limit, value in ((low_hit[:, i], sensor_range.low[i], w[:, i].min()),
                                  (high_hit[:, i], sensor_range.high[i], w[:, i].max())):
            if hit.any():
                where = f" ({sensor_range.source})" if sensor_range.source else ""
                return (f"saturated: {name} reads {value:.4g} {unit} in {int(hit.sum())} of {len(w)} samples, "
                        f"within {margin[i]:.3g} {unit} of the sensor's limit {limit:.4g} {unit} "
                        f"(range {sensor_range.low[i]:.4g}..{sensor_range.high[i]:.4g} {unit}{where})")
    return ""


@dataclass(frozen=True)
class PayloadEstimate:
    """One stage's weighing: what ``fixture_msgs/msg/PayloadEstimate`` carries (SI, object frame).

    ``cog_m[2]`` is the file's z (not observable); ``cog_sigma_m[2]`` is NaN. Refused: ``accepted``
    False, ``reason`` = ``"<code>: <detail>"`` and the numbers NaN where they were not reached.
    """

    stage: int
    accepted: bool
    reason: str = ""
    mass_kg: float = NAN
    mass_sigma_kg: float = NAN
    cog_m: Tuple[float, float, float] = (NAN, NAN, NAN)
    cog_sigma_m: Tuple[float, float, float] = (NAN, NAN, NAN)
    sample_count: int = 0
    file_mass_kg: float = NAN
    file_cog_m: Tuple[float, float, float] = (NAN, NAN, NAN)
    removed_mass_kg: float = NAN
    removed_mass_sigma_kg: float = NAN
    window_start_ns: int = 0
    window_end_ns: int = 0
    object: str = ""

    @property
    def code(self) -> str:
        """The reason's code (``not_stationary``, ...), '' when accepted."""
        return self.reason.split(":", 1)[0] if self.reason else ""

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = [_json_num(x) for x in v]
            elif isinstance(v, float):
                d[k] = _json_num(v)
        return d

    def describe(self) -> str:
        """One log line against the file, e.g. ``stage 1: mass 0.41 kg (file 0.31 kg, +32 %),
        CoG (71, -30) mm (file (80, -22) mm, 12 mm off)``."""
        if not self.accepted:
            return f"stage {self.stage}: no estimate ({self.reason})"
        text = f"stage {self.stage}: mass {self.mass_kg:.3g} kg"
        if math.isfinite(self.file_mass_kg) and self.file_mass_kg > 0:
            pct = 100.0 * (self.mass_kg - self.file_mass_kg) / self.file_mass_kg
            text += f" (file {self.file_mass_kg:.3g} kg, {round(pct):+d} %)"     # never "-0 %"
        x, y = (1000.0 * v for v in self.cog_m[:2])
        text += f", CoG ({x:.0f}, {y:.0f}) mm"
        fx, fy = (1000.0 * v for v in self.file_cog_m[:2])
        if math.isfinite(fx) and math.isfinite(fy):
            text += f" (file ({fx:.0f}, {fy:.0f}) mm, {self.cog_error_m() * 1000.0:.0f} mm off)"
        if math.isfinite(self.removed_mass_kg):
            text += f"; removed since stage {self.stage - 1}: {self.removed_mass_kg:.3g} kg"
        return text

    def mass_error(self) -> float:
        """(identified - file) / file; NaN without both."""
        if not (self.accepted and math.isfinite(self.file_mass_kg) and self.file_mass_kg > 0):
            return NAN
        return (self.mass_kg - self.file_mass_kg) / self.file_mass_kg

    def cog_error_m(self) -> float:
        """Horizontal distance identified CoG - file CoG [m]; NaN without both."""
        if not self.accepted:
            return NAN
        return float(math.hypot(self.cog_m[0] - self.file_cog_m[0], self.cog_m[1] - self.file_cog_m[1]))


def _json_num(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _as_samples(samples) -> np.ndarray:
    w = np.asarray(samples, float)
    if w.ndim != 2 or w.shape[1] != 6:
        raise IdentificationError(f"wrench samples: shape {w.shape}: expected n x 6 [Fx, Fy, Fz, Mx, My, Mz]")
    return w[np.all(np.isfinite(w), axis=1)]


def _frames(sensor_T_object) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    T = np.asarray(sensor_T_object, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise IdentificationError(f"sensor_T_object: shape {T.shape}: expected a finite 4 x 4 transform")
    R, t = T[:3, :3], T[:3, 3]
    return R, t, T


def stationarity(samples, config: IdentificationConfig = IdentificationConfig()) -> str:
    """Why ``samples`` (n x 6) are not a stationary window ('' when they are): spread or drift of
    an axis beyond the config's thresholds."""
    w = _as_samples(samples)
    if len(w) < config.min_samples:
        return f"too_few_samples: {len(w)} finite samples, need {config.min_samples}"
    names = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
    std = w.std(axis=0)
    third = max(1, len(w) // 3)
    drift = np.abs(w[-third:].mean(axis=0) - w[:third].mean(axis=0))
    for i, name in enumerate(names):
        force = i < 3
        unit = "N" if force else "N*m"
        s_lim = config.max_force_std_n if force else config.max_torque_std_nm
        d_lim = config.max_force_drift_n if force else config.max_torque_drift_nm
        if std[i] > s_lim:
            return f"not_stationary: {name} spreads {std[i]:.3g} {unit} (std), limit {s_lim:g} {unit}"
        if drift[i] > d_lim:
            return f"not_stationary: {name} drifts {drift[i]:.3g} {unit} over the window, limit {d_lim:g} {unit}"
    return ""


def measure_baseline(samples, config: IdentificationConfig = IdentificationConfig(),
                     stamp_ns: int = 0, sensor_range: Optional[SensorRange] = None) -> Baseline:
    """The empty fixture's baseline from a window of samples (their mean).

    Raises:
        IdentificationError: the window is too short, saturated (``sensor_range`` given) or not
            stationary (the reason named).
    """
    w = _as_samples(samples)
    why = saturation(w, sensor_range, config) if len(w) >= config.min_samples else ""
    why = why or stationarity(w, config)
    if why:
        raise IdentificationError(f"empty-fixture baseline refused: {why}")
    return Baseline(w.mean(axis=0), len(w), stamp_ns)


def _solve(mean6: np.ndarray, up: np.ndarray, R: np.ndarray, t: np.ndarray, z_obj: float,
           g: float) -> np.ndarray:
    """(mass, x_obj, y_obj, z_obj) from a baseline-subtracted mean wrench."""
    F, M = mean6[:3], mean6[3:]
    W = float(F @ up)
    r_perp = np.cross(up, M) / W                          # CoG across the vertical, sensor frame
    # object frame: p = R^T (r - t); the unobservable part along the vertical fixed by the file's z
    Rt = R.T
    base = Rt @ (r_perp - t)
    along = Rt @ up
    lam = 0.0
    if math.isfinite(z_obj) and abs(along[2]) > 1e-9:
        lam = (z_obj - base[2]) / along[2]
    p = base + lam * along
    return np.array([W / g, p[0], p[1], p[2] if math.isfinite(z_obj) else NAN])


def estimate_payload(samples, baseline: Optional[Baseline], sensor_T_object, *, stage: int,
                     up_sensor=(0.0, 0.0, 1.0), file_mass_kg: float = NAN,
                     file_cog_m: Sequence[float] = (NAN, NAN, NAN), tool_active: bool = False,
                     config: IdentificationConfig = IdentificationConfig(),
                     window_start_ns: int = 0, window_end_ns: int = 0, obj: str = "",
                     sensor_range: Optional[SensorRange] = None) -> PayloadEstimate:
    """Mass and CoG of the held product from a window of F/T samples.

    Args:
        samples: n x 6 ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N*m), sensor frame, force-plate convention
            (the table's wrench on the fixture: a load reads +F_z).
        baseline: the empty fixture's wrench (None: refused, ``no_baseline``).
        sensor_T_object: 4 x 4 pose of the object frame in the sensor frame (the cell geometry).
        stage: the stage weighed.
        up_sensor: the upward vertical in the sensor frame (unit vector).
        file_mass_kg, file_cog_m: the product file's values (the CoG's z is taken from it).
        tool_active: the arm reported an operation (or a trial was active) during the window.
        config: the thresholds.
        window_start_ns, window_end_ns, obj: carried into the estimate.
        sensor_range: the sensor's measuring range as its stream reports it (None: not checked,
            and a saturated window cannot be told from a load).

    Returns:
        An accepted estimate, or a refused one whose ``reason`` names why (never raises for a
        bad window; raises :class:`IdentificationError` for malformed arguments).
    """
    R, t, _ = _frames(sensor_T_object)
    up = np.asarray(up_sensor, float)
    if up.shape != (3,) or not np.isfinite(up).all() or np.linalg.norm(up) < 1e-9:
        raise IdentificationError(f"up_sensor = {up_sensor!r}: expected a finite non-zero 3-vector")
    up = up / np.linalg.norm(up)
    w = _as_samples(samples)
    file_cog = tuple(float(v) for v in file_cog_m)
    if len(file_cog) != 3:
        raise IdentificationError(f"file_cog_m = {file_cog_m!r}: expected x, y, z")
    common = dict(stage=int(stage), sample_count=len(w), file_mass_kg=float(file_mass_kg), file_cog_m=file_cog,
                  window_start_ns=int(window_start_ns), window_end_ns=int(window_end_ns), object=obj)

    def refused(reason: str, **reached) -> PayloadEstimate:
        return PayloadEstimate(accepted=False, reason=reason, **reached, **common)

    if baseline is None:
        return refused("no_baseline: no empty-fixture baseline was taken (the wrench with the layout "
                       "applied before the product goes on)")
    if len(w) < config.min_samples:
        return refused(f"too_few_samples: {len(w)} finite samples, need {config.min_samples}")
    if tool_active:
        return refused("tool_active: the arm ran an operation during the window")
    why = saturation(w, sensor_range, config) or stationarity(w, config)
    if why:
        return refused(why)
    d = w - baseline.wrench
    mean = d.mean(axis=0)
    F, M = mean[:3], mean[3:]
    W = float(F @ up)
    lateral = float(np.linalg.norm(F - W * up))
    if lateral > config.max_lateral_force_n:
        return refused(f"tool_contact: horizontal force {lateral:.3g} N (a weight has none), limit "
                       f"{config.max_lateral_force_n:g} N")
    vertical = abs(float(M @ up))
    if vertical > config.max_vertical_torque_nm:
        return refused(f"tool_contact: moment about the vertical {vertical:.3g} N*m (a weight has none), "
                       f"limit {config.max_vertical_torque_nm:g} N*m")
    g = config.gravity_m_s2
    if W < config.min_weight_n:
        # the mass it came to stays in the estimate: at a stage's start a product that weighs
        # nothing (or less than the empty fixture) is implausible, not merely unweighed
        return refused(f"no_load: weight {W:.3g} N above the baseline, need {config.min_weight_n:g} N",
                       mass_kg=W / g)
    sol = _solve(mean, up, R, t, file_cog[2], g)
    # standard error of the mean, propagated linearly (numerical Jacobian: exact enough, and the
    # axes' correlations come with the covariance)
    cov = np.cov(d, rowvar=False, ddof=1) / len(d) if len(d) > 1 else np.zeros((6, 6))
    J = np.zeros((3, 6))
    for i in range(6):
        h = 1e-6 * max(1.0, abs(mean[i]))
        e = np.zeros(6)
        e[i] = h
        J[:, i] = (_solve(mean + e, up, R, t, file_cog[2], g)[:3] - _solve(mean - e, up, R, t, file_cog[2], g)[:3]) / (2 * h)
    sig = np.sqrt(np.maximum(np.diag(J @ cov @ J.T), 0.0))
    return PayloadEstimate(accepted=True, mass_kg=float(sol[0]), mass_sigma_kg=float(sig[0]),
                           cog_m=(float(sol[1]), float(sol[2]), float(sol[3])),
                           cog_sigma_m=(float(sig[1]), float(sig[2]), NAN), **common)


def removed_mass(before: PayloadEstimate, after: PayloadEstimate) -> Tuple[float, float]:
    """(mass, sigma) of what was removed between two stages: the drop in identified mass,
    ``before - after``; (NaN, NaN) unless both were accepted."""
    if not (before.accepted and after.accepted):
        return NAN, NAN
    return (before.mass_kg - after.mass_kg, math.hypot(before.mass_sigma_kg, after.mass_sigma_kg))


def with_removed(estimate: PayloadEstimate, previous: Optional[PayloadEstimate]) -> PayloadEstimate:
    """``estimate`` with ``removed_mass_kg`` filled in from the previous stage's estimate (the
    stage just before; anything else leaves it NaN)."""
    if previous is None or previous.stage != estimate.stage - 1:
        return estimate
    m, s = removed_mass(previous, estimate)
    return replace(estimate, removed_mass_kg=m, removed_mass_sigma_kg=s)


def chain_removed(estimates: Iterable[PayloadEstimate]) -> List[PayloadEstimate]:
    """Estimates ordered by stage, each with the drop from the stage before filled in."""
    out: List[PayloadEstimate] = []
    for est in sorted(estimates, key=lambda e: e.stage):
        out.append(with_removed(est, out[-1] if out else None))
    return out


def plausibility_fault(estimate: PayloadEstimate, factor: float) -> str:
    """``"implausible_mass: ..."`` when an estimate's mass is <= 0 or off the file's by more than
    ``factor`` either way (more than ``factor`` times, or less than 1 / ``factor`` of it); ''
    otherwise. Judged: accepted estimates, and ``no_load`` refusals (the product weighs next to
    nothing or less than the empty fixture: its mass is kept); any other refusal has no mass."""
    if not (factor > 1.0 and math.isfinite(factor)):
        raise IdentificationError(f"mass factor = {factor!r}: must be a finite number > 1")
    m, f = estimate.mass_kg, estimate.file_mass_kg
    if not (estimate.accepted or (estimate.code == "no_load" and math.isfinite(m))):
        return ""
    if not m > 0:
        return (f"{IMPLAUSIBLE_MASS}: stage {estimate.stage} weighs {m:.3g} kg (<= 0"
                + ("" if estimate.accepted else ": no heavier than the empty-fixture baseline") + ")")
    if math.isfinite(f) and f > 0 and not f / factor <= m <= f * factor:
        return (f"{IMPLAUSIBLE_MASS}: stage {estimate.stage} weighs {m:.3g} kg, the file says {f:.3g} kg "
                f"(more than {factor:g} times off)")
    return ""


def weak_hands(vacuum_losses: Iterable[Tuple[int, int]], excused: Iterable[Tuple[int, int]] = (),
               grace_ns: int = 2_000_000_000) -> List[int]:
    """Hands that lost vacuum, from ``(stamp_ns, hand_id)`` losses (the fixture's ``vacuum_lost``
    faults), except those inside an ``excused`` interval ``(start_ns, end_ns)`` extended by
    ``grace_ns`` (the directional tests load until support is lost: a loss there is their end)."""
    spans = [(int(a), int(b) + int(grace_ns)) for a, b in excused]
    out = set()
    for stamp, hand in vacuum_losses:
        if int(hand) > 0 and not any(a <= stamp <= b for a, b in spans):
            out.add(int(hand))
    return sorted(out)


def repair_input(estimates: Iterable[PayloadEstimate], weak: Iterable[int] = ()) -> Dict[str, object]:
    """The repair planner's measured input (``fixture-planner repair --measured M.json``):
    ``{"stages": {"S": {"mass_kg": m, "cog_m": [x, y, z]}}, "weak_hands": [ids]}`` from the
    accepted estimates (the last one per stage; a refused stage is left out, so the planner keeps
    the file's values there). ``z`` is the file's."""
    stages: Dict[str, Dict[str, object]] = {}
    for est in estimates:
        if est.accepted:
            stages[str(int(est.stage))] = {"mass_kg": float(est.mass_kg), "cog_m": [float(v) for v in est.cog_m]}
    return {"stages": dict(sorted(stages.items(), key=lambda kv: int(kv[0]))),
            "weak_hands": sorted({int(h) for h in weak})}


def sensor_T_object(cell_geometry) -> np.ndarray:
    """The object frame's pose in the sensor frame, from a ``cell_description`` CellGeometry."""
    return np.linalg.inv(cell_geometry.world_T("ft_sensor")) @ cell_geometry.world_T("object")


def up_in_sensor(cell_geometry) -> np.ndarray:
    """The world's upward vertical in the sensor frame."""
    return cell_geometry.world_T("ft_sensor")[:3, :3].T @ np.array([0.0, 0.0, 1.0])


__all__ = ["REASONS", "IMPLAUSIBLE_MASS", "IdentificationError", "IdentificationConfig", "Baseline",
           "SensorRange", "PayloadEstimate", "saturation", "stationarity", "measure_baseline", "estimate_payload", "removed_mass",
           "with_removed", "chain_removed", "plausibility_fault", "weak_hands", "repair_input",
           "sensor_T_object", "up_in_sensor"]
