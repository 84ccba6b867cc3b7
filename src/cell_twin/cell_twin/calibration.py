"""Break-away calibration of the simulated suction.

DESIGN.md warns that a suction model's nominal gain is not its break-away force. Here each seal breaks
on the interface wrench measured from MuJoCo's constraint forces, so the check is direct: a single
hand holds a light disc; an upward force (:func:`pull_test`) or a torque about the hand axis
(:func:`twist_test`) or a sideways force (:func:`shear_test`, the slip break-away on a product
surface of a given friction) ramps up at the hand's axis until the seal lets go, and the load at
that moment, less the disc's weight, is the measured break-away. :func:`calibrate_models` runs both for every
catalogue model and compares with the paper's F_suc / T_suc (Table tab:sgb_models).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, List, Optional, Tuple, Union

import trimesh

from .spec import CellGeometry, HandSpec, StageSpec, TwinConfig
from .twin import CellTwin

RIG_DISC_RADIUS_M = 0.05
RIG_DISC_THICKNESS_M = 0.01


@dataclass
class CalibrationResult:
    """Measured vs nominal break-away of one model (N, N*m; ratio = measured / nominal)."""

    model: str
    f_suc_n: float
    f_break_n: float
    f_reason: str
    t_suc_nm: float
    t_break_nm: float
    t_reason: str

    @property
    def f_ratio(self) -> float:
        return self.f_break_n / self.f_suc_n

    @property
    def t_ratio(self) -> float:
        return self.t_break_nm / self.t_suc_nm


def _rig(hand: Union[HandSpec, str], disc_mass_kg: float, config: Optional[TwinConfig],
         surface_friction: Optional[float] = None) -> CellTwin:
    config = config or TwinConfig.default()
    disc = trimesh.creation.cylinder(radius=RIG_DISC_RADIUS_M, height=RIG_DISC_THICKNESS_M, sections=48)
    bottom = -0.5 * RIG_DISC_THICKNESS_M
    if isinstance(hand, str):
        spec = HandSpec.from_model(0, hand, (0.0, 0.0, bottom), config=config)
    else:
        spec = HandSpec(**{**{k: getattr(hand, k) for k in hand.__dataclass_fields__ if k != "config"},
                           "id": 0, "position_obj": (0.0, 0.0, bottom), "vacuum_on": True})
    stage = StageSpec("calibration disc", disc, disc_mass_kg, (0.0, 0.0, 0.0), surface_friction=surface_friction)
    return CellTwin(stage, [spec], CellGeometry(), config)


def _ramp_until_unseal(twin: CellTwin, wrench_of_load, rate: float, max_load: float) -> Tuple[float, str]:
    n0 = len(twin.events)
    t0 = twin.time
    load = 0.0
    while load < max_load:
        load = rate * (twin.time - t0 + twin.timestep)
        f, t = wrench_of_load(load)
        twin.apply_wrench_at((0.0, 0.0, -0.5 * RIG_DISC_THICKNESS_M), f, t)
        twin.step(1)
        for ev in twin.events[n0:]:
            if ev.kind == "unseal":
                return load, ev.reason
    return float("nan"), "held"


def pull_test(hand: Union[HandSpec, str], rate_per_fsuc_s: float = 2.0, disc_mass_kg: float = 0.05,
              config: Optional[TwinConfig] = None) -> Tuple[float, str]:
    """Pull a sealed hand's disc straight up with a force rising at ``rate_per_fsuc_s`` * F_suc per s.

    Returns:
        (measured tensile break-away in N = applied force at the break minus the disc weight, reason).
    """
    twin = _rig(hand, disc_mass_kg, config)
    f_suc = twin.hands[0].f_suc_n
    w = disc_mass_kg * twin.config.sim.gravity_m_s2
    load, reason = _ramp_until_unseal(twin, lambda x: ((0.0, 0.0, x), (0.0, 0.0, 0.0)),
                                      rate_per_fsuc_s * f_suc, 3.0 * f_suc + w)
    return load - w, reason


def twist_test(hand: Union[HandSpec, str], rate_per_tsuc_s: float = 2.0, disc_mass_kg: float = 0.05,
               config: Optional[TwinConfig] = None) -> Tuple[float, str]:
    """Twist a sealed hand's disc about the hand axis with a torque rising at ``rate_per_tsuc_s`` * T_suc per s.

    Returns:
        (measured torsional break-away in N*m, reason).
    """
    twin = _rig(hand, disc_mass_kg, config)
    t_suc = twin.hands[0].t_suc_nm
    return _ramp_until_unseal(twin, lambda x: ((0.0, 0.0, 0.0), (0.0, 0.0, x)),
                              rate_per_tsuc_s * t_suc, 3.0 * t_suc)


def shear_test(hand: Union[HandSpec, str], surface_friction: Optional[float] = None,
               rate_per_fsuc_s: float = 0.5, disc_mass_kg: float = 0.05,
               config: Optional[TwinConfig] = None) -> Tuple[float, str]:
    """Push a sealed hand's disc sideways (+x, in the pad's surface plane, so no moment) with a
    force rising at ``rate_per_fsuc_s`` * F_suc per s, on a product surface of friction
    ``surface_friction`` (``None``: the hand's own friction).

    Returns:
        (measured slip break-away in N, reason); the seal rule says ``mu (F_suc + W)``.
    """
    twin = _rig(hand, disc_mass_kg, config, surface_friction)
    f_suc = twin.hands[0].f_suc_n
    return _ramp_until_unseal(twin, lambda x: ((x, 0.0, 0.0), (0.0, 0.0, 0.0)),
                              rate_per_fsuc_s * f_suc, 3.0 * f_suc)


def calibrate_models(models: Optional[Iterable[str]] = None, config: Optional[TwinConfig] = None
                     ) -> List[CalibrationResult]:
    """Pull and twist tests for each model (default: every model in the configuration)."""
    config = config or TwinConfig.default()
    out = []
    for name in (models or sorted(config.models)):
        m = config.model(name)
        fb, fr = pull_test(name, config=config)
        tb, tr = twist_test(name, config=config)
        out.append(CalibrationResult(name, m.f_suc_n, fb, fr, m.t_suc_nm, tb, tr))
    return out


def format_table(results: Iterable[CalibrationResult]) -> str:
    """Plain-text table of :func:`calibrate_models` results."""
    lines = [f"{'model':6s} {'F_suc N':>8s} {'break N':>8s} {'ratio':>6s} {'T_suc Nm':>9s} {'break Nm':>9s} "
             f"{'ratio':>6s}  reasons"]
    for r in results:
        lines.append(f"{r.model:6s} {r.f_suc_n:8.2f} {r.f_break_n:8.2f} {r.f_ratio:6.3f} {r.t_suc_nm:9.3f} "
                     f"{r.t_break_nm:9.3f} {r.t_ratio:6.3f}  {r.f_reason}/{r.t_reason}")
    return "\n".join(lines)
