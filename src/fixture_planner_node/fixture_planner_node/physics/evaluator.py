"""Cross-stage physics evaluator: maps candidate layouts to every stage and scores them.

A candidate x_k is three hand positions ``positions[k]`` (3, 3) [m, object frame] and three model
indices ``models[k]`` (3,) into the product's model table; hand index i is the module with id i + 1.
Only x, y of a position are used: at each stage the hand is mapped to the nearest G_s point within
d_map and takes that point's height (Eq. stage_resolved_contact).

Per stage and candidate (vectorised over candidates, one numpy pass per stage):

1. mapping, perimeter coverage -> active set A_{k,s}; spacing (Eq. collision_constraint) between
   active hands (3-D mapped positions); boundary margins d_edge.
2. support region H = exact hull of the active suction circles; signed tipping margin of the
   nominal CoG and of each CoG-uncertainty case.
3. load cases: gravity only, then each operation of the stage on its own; external wrench about
   each CoG case (Eq. external_wrench); minimum-norm least-squares forces and torsion (Eq.
   force_torque_demand); capacities (Eq. force_torque_capacity).
4. h_{k,s} = geometry ok & nominal tipping margin >= minimum & every load case passes at the
   nominal CoG. r_stab = fraction of (CoG case x load case) that pass tipping and capacities.
5. score components, Q_{k,s}, violation degree v_{k,s}; then C_k, Q_rob, Q_k, J_k.

Build an evaluator at the edge with :func:`fixture_planner_node.resolve.load_evaluator` (a product
name or folder and a configuration file), or directly from objects: ``Evaluator(product,
load_config(path, product=product))``.

Example:
    >>> import numpy as np
    >>> from fixture_planner_node.resolve import load_evaluator
    >>> ev = load_evaluator("screwdriver")
    >>> rng = np.random.default_rng(0)
    >>> pos = ev.sample_domain(rng, 1000)                    # (1000, 3, 3) on G_0
    >>> mdl = rng.integers(0, len(ev.models), size=(1000, 3))
    >>> res = ev.evaluate_batch(pos, mdl, weights="J4")
    >>> res.J.shape, res.quality.shape
    ((1000,), (1000, 4))
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from itertools import combinations
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..config import ObjectiveWeights, PlannerConfig, load_config
from ..errors import ConfigError, LayoutError
from ..products import ModelTable, Product
from cell_description.hands import hand_catalogue

from . import allocation, directional_limits, scores, support_region
from .thresholds import at_least, at_most, compare
from .surface import Grid, StageSurface, build_stage_surface

PAIRS = tuple(combinations(range(3), 2))
GRAVITY_ONLY = "gravity only"


def _ratio(demand: np.ndarray, capacity: np.ndarray) -> np.ndarray:
    """demand / capacity (both >= 0), 0 where there is no demand, inf where a demand meets no capacity."""
    demand, capacity = np.broadcast_arrays(np.asarray(demand, float), np.asarray(capacity, float))
    out = np.where(demand > 0, np.inf, 0.0)
    np.divide(demand, capacity, out=out, where=capacity > 0)
    return out


@dataclass
class StageData:
    """Everything the evaluator precomputes for one stage."""

    index: int
    name: str
    surface: StageSurface
    mass: float
    cog: np.ndarray            # (3,) nominal CoG [m]
    cog_cases: np.ndarray      # (Cc, 3) nominal first, then the uncertainty cases [m]
    load_names: List[str]      # (L,) "gravity only", then the operations
    load_kinds: List[str]
    load_points: np.ndarray    # (L, 3) application points [m] (the CoG for gravity only)
    load_forces: np.ndarray    # (L, 3) task forces [N]
    t_op: np.ndarray           # (L,) direct torque about z [N*m]
    wrench: np.ndarray         # (Cc, L, 6) external wrench about each CoG case
    w_red: np.ndarray          # (Cc, L, 3) its F_z, M_x, M_y rows
    area_ref: float            # area_ref_fraction * footprint area [m^2]


@dataclass
class BatchEvaluation:
    """Result of :meth:`Evaluator.evaluate_batch` for N candidates over S stages (numpy arrays).

    Per stage (N, S): ``quality`` Q_{k,s}, ``feasible`` h_{k,s}, ``violation`` v_{k,s},
    ``soft_feasibility`` c_{k,s}, ``n_active``, ``tip_margin`` (nominal CoG, m), ``r_stab``.
    Per candidate (N,): ``C``, ``Q_rob``, ``Q``, ``J``.
    Stage 0 (for the BO features and the feasibility proxy): ``d_edge0`` (N, 3) boundary margins [m]
    (0 for a hand that is not mapped), ``mapped0`` (N, 3, 3) mapped positions (NaN if not mapped),
    ``valid0`` (N, 3) hand mapped and covered at stage 0, ``geometric0`` (N,) stage-0 geometric
    feasibility, ``min_margin_norm0`` (N,) min_i clip(d_edge0 / d_norm, 0, 1), and ``proxy`` (N,)
    = mean of (fraction of valid hands, geometric0, min_margin_norm0) in [0, 1].
    """

    stage_names: List[str]
    weights: ObjectiveWeights
    quality: np.ndarray
    feasible: np.ndarray
    violation: np.ndarray
    soft_feasibility: np.ndarray
    n_active: np.ndarray
    tip_margin: np.ndarray
    r_stab: np.ndarray
    C: np.ndarray
    Q_rob: np.ndarray
    Q: np.ndarray
    J: np.ndarray
    d_edge0: np.ndarray
    mapped0: np.ndarray
    valid0: np.ndarray
    geometric0: np.ndarray
    min_margin_norm0: np.ndarray
    proxy: np.ndarray

    @property
    def all_feasible(self) -> np.ndarray:
        """(N,) feasible at every stage."""
        return self.feasible.all(axis=1)

    def __len__(self) -> int:
        return len(self.J)


@dataclass
class StageSetEvaluation:
    """Result of :meth:`Evaluator.evaluate_stages`: per stage of ``stages`` (N, len(stages))
    ``feasible``, ``quality``, ``violation``; per candidate (N,) ``C``, ``Q_rob``, ``Q``, ``J`` over
    those stages alone."""

    stages: List[int]
    weights: ObjectiveWeights
    feasible: np.ndarray
    quality: np.ndarray
    violation: np.ndarray
    C: np.ndarray
    Q_rob: np.ndarray
    Q: np.ndarray
    J: np.ndarray

    @property
    def all_feasible(self) -> np.ndarray:
        return self.feasible.all(axis=1)


class Evaluator:
    """Precomputed cross-stage evaluator of one product under one configuration.

    Args:
        product: the loaded :class:`Product`.
        config: its configuration, built by :func:`~fixture_planner_node.config.load_config` with
            ``product=product`` (the product's ``evaluator:`` block merged in) and used as it is;
            default ``load_config(product=product)`` (the packaged file).

    Raises:
        TypeError: ``product`` is a name or a path (resolve it at the edge: :func:`load_evaluator`).
        ConfigError: ``config`` was built without this product's ``evaluator:`` block.
    """

    def __init__(self, product: Product, config: Optional[PlannerConfig] = None):
        if not isinstance(product, Product):
            raise TypeError(f"Evaluator takes a loaded Product, got {type(product).__name__} {product!r}; "
                            "resolve names with fixture_planner_node.resolve.load_evaluator")
        if config is None:
            config = load_config(product=product)
        elif not isinstance(config, PlannerConfig):
            raise TypeError(f"Evaluator takes a PlannerConfig (fixture_planner_node.config.load_config), "
                            f"got {type(config).__name__}")
        elif product.evaluator_overrides and str(product.source) not in config.layer_sources:
            raise ConfigError(f"{product.source}: the configuration was built without this product's evaluator: "
                              "block; build it with load_config(..., product=product)")
        self.product = product
        self.config = config
        self.models: ModelTable = self.product.models
        #: (n_models,) pad <-> product friction mu_s per model (the product's rows, else the
        #: catalogue's by name; assumed, see cell_description/data/hands.yaml)
        if self.models.friction is not None:
            self.friction = np.asarray(self.models.friction, float)
        else:
            cat = hand_catalogue()
            self.friction = np.array([cat.friction(n) for n in self.models.names], float)
        sc = self.config.surface
        lo = np.min([s.vertices.min(0) for s in self.product.stages], axis=0)
        hi = np.max([s.vertices.max(0) for s in self.product.stages], axis=0)
        self.grid = Grid.covering(lo, hi, sc.grid_pitch_m, sc.grid_pad_m)
        self.stages: List[StageData] = [self._prepare_stage(st) for st in self.product.stages]

    # ------------------------------------------------------------------ preparation
    def _prepare_stage(self, st) -> StageData:
        cfg = self.config
        surf = build_stage_surface(st.vertices, st.faces, self.models.r_suc, cfg.surface, grid=self.grid,
                                   source=f"{self.product.source}: stages.{st.index}.mesh")
        return self._stage_loads(st, surf, st.mass, np.asarray(st.cog, float))

    def _stage_loads(self, st, surf: StageSurface, mass: float, cog: np.ndarray) -> StageData:
        """The stage's load cases for a mass [kg] and CoG [m] on its (already built) surface."""
        cfg = self.config
        offs = np.asarray(cfg.physics.cog_uncertainty_offsets_m, float).reshape(-1, 3)
        cog_cases = np.concatenate([cog[None, :], cog[None, :] + offs], axis=0)
        names, kinds, pts, forces, torques = [GRAVITY_ONLY], ["gravity"], [cog], [np.zeros(3)], [0.0]
        for op in st.operations:
            names.append(op.name)
            kinds.append(op.kind)
            pts.append(op.point)
            forces.append(op.force)
            torques.append(op.torque)
        pts, forces, torques = np.array(pts), np.array(forces), np.array(torques)
        # gravity-only case: the (zero) task force acts at the CoG of each case
        p_op = np.broadcast_to(pts[None], (len(cog_cases),) + pts.shape).copy()
        p_op[:, 0, :] = cog_cases
        wrench = allocation.external_wrench(mass, cfg.physics.g0_m_s2, np.array(cfg.physics.gravity_direction),
                                            cog_cases[:, None, :], forces[None], p_op, torques[None])
        return StageData(st.index, st.name, surf, float(mass), cog.copy(), cog_cases, names, kinds, pts, forces,
                         torques, wrench, wrench[..., 2:5].copy(),
                         cfg.quality.area_ref_fraction * surf.footprint_area)

    def with_mass_properties(self, properties: Dict[int, Tuple[float, Sequence[float]]]) -> "Evaluator":
        """A copy whose stages ``properties`` keys name carry another mass [kg] and CoG (3,) [m]
        (e.g. measured ones; :mod:`fixture_planner_node.repair`); surfaces, models and
        configuration are shared with this evaluator (nothing is rebuilt but the load cases)."""
        import copy

        out = copy.copy(self)
        out.stages = list(self.stages)
        for s, (mass, cog) in properties.items():
            st = self.product.stages[int(s)]
            out.stages[int(s)] = self._stage_loads(st, self.stages[int(s)].surface, float(mass),
                                                   np.asarray(cog, float).reshape(3))
        return out

    # ------------------------------------------------------------------ candidate domain
    @property
    def n_stages(self) -> int:
        return len(self.stages)

    @property
    def domain_points(self) -> np.ndarray:
        """(nG0, 3) the stage-0 candidate domain G_0 [m]."""
        return self.stages[0].surface.g_points

    def map_to_domain(self, positions: np.ndarray) -> np.ndarray:
        """Project positions (..., 3) [m] onto the nearest G_0 point in XY (no distance limit);
        returns (..., 3) points of G_0 (their z is the surface height)."""
        positions = np.asarray(positions, float)
        surf = self.stages[0].surface
        idx, _ = surf.map_to_good(positions[..., :2], np.inf)
        return surf.g_points[idx]

    @property
    def domain_bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``: (3,) bounds [m] of G_0 (for normalising coordinates, e.g. BO features)."""
        g = self.domain_points
        return g.min(axis=0), g.max(axis=0)

    def covered_domain(self, model: int) -> np.ndarray:
        """Indices into :attr:`domain_points` where a hand of ``model`` is active at stage 0
        (perimeter coverage >= cov_min)."""
        return np.nonzero(at_least(self.stages[0].surface.cov[int(model), :-1], self.config.surface.cov_min))[0]

    def sample_domain(self, rng: np.random.Generator, n: int, models: Optional[np.ndarray] = None) -> np.ndarray:
        """(n, 3, 3) layouts whose hands are drawn uniformly from G_0, or, with ``models`` (n, 3),
        each hand from the part of G_0 its own model covers (:meth:`covered_domain`)."""
        g = self.domain_points
        if models is None:
            return g[rng.integers(0, len(g), size=(n, 3))]
        models = np.asarray(models, np.int64).reshape(n, 3)
        out = np.empty((n, 3, 3))
        for m in np.unique(models):
            idx = self.covered_domain(m)
            if len(idx) == 0:
                idx = np.arange(len(g))
            sel = models == m
            out[sel] = g[idx[rng.integers(0, len(idx), int(sel.sum()))]]
        return out

    # ------------------------------------------------------------------ input checks
    def _check(self, positions, models) -> Tuple[np.ndarray, np.ndarray]:
        try:
            pos = np.asarray(positions, dtype=float)
        except (TypeError, ValueError):
            raise LayoutError("positions must be numeric, shape (N, 3, 3) [m]") from None
        if pos.ndim == 2:
            pos = pos[None]
        if pos.ndim != 3 or pos.shape[1:] != (3, 3):
            raise LayoutError(f"positions must have shape (N, 3, 3) [m], got {pos.shape}")
        if not np.isfinite(pos).all():
            raise LayoutError("positions contain non-finite values")
        mdl = np.asarray(models)
        if mdl.ndim == 1:
            mdl = mdl[None]
        if mdl.shape != pos.shape[:2]:
            raise LayoutError(f"models must have shape (N, 3) matching positions, got {mdl.shape}")
        if not np.issubdtype(mdl.dtype, np.integer):
            if not np.all(np.equal(np.mod(mdl, 1), 0)):
                raise LayoutError("models must be integer indices into the product's model table")
            mdl = mdl.astype(np.int64)
        if mdl.size and (mdl.min() < 0 or mdl.max() >= len(self.models)):
            raise LayoutError(f"model indices must lie in [0, {len(self.models) - 1}] "
                              f"({', '.join(self.models.names)}), got {int(mdl.min())}..{int(mdl.max())}")
        return pos, mdl.astype(np.int64)

    # ------------------------------------------------------------------ one stage, vectorised
    def _stage(self, s: int, pos: np.ndarray, mdl: np.ndarray, detail: bool = False,
               capacity_scale: Optional[np.ndarray] = None) -> Dict[str, np.ndarray]:
        cfg = self.config
        st = self.stages[s]
        surf = st.surface
        m = self.models
        N = len(pos)
        idx, dist = surf.map_to_good(pos[..., :2], cfg.surface.d_map_m)  # (N, 3)
        n_g = surf.n_good
        mapped = idx < n_g
        g_ext = np.concatenate([surf.g_points, np.zeros((1, 3))], axis=0)
        gp = g_ext[idx]  # (N, 3, 3)
        cov = surf.cov[mdl, idx]
        active = mapped & at_least(cov, cfg.surface.cov_min)
        n_act = active.sum(axis=1)
        r_suc, r_phy = m.r_suc[mdl], m.r_phy[mdl]
        f_cap = m.f_suc[mdl] / cfg.physics.alpha_sf
        t_cap = m.t_suc[mdl]
        if capacity_scale is not None:  # (N, 3, 2): per hand, suction force and torsion factors (a weak seal)
            f_cap = f_cap * capacity_scale[..., 0]
            t_cap = t_cap * capacity_scale[..., 1]

        collide = np.zeros((N, 3), bool)  # per pair
        gaps = np.zeros((N, 3))
        for p, (i, j) in enumerate(PAIRS):
            dij = np.sqrt(((gp[:, i] - gp[:, j]) ** 2).sum(axis=1))
            need = r_phy[:, i] + r_phy[:, j] + cfg.geometry.d_gap_m
            gaps[:, p] = dij - need
            collide[:, p] = active[:, i] & active[:, j] & ~at_least(dij, need)
        d_edge = surf.d_edge[idx]
        edge_ok = ~active | at_least(d_edge, cfg.geometry.d_edge_min_m)
        enough = n_act >= (cfg.geometry.min_active_hands_stage0 if s == 0 else cfg.geometry.min_active_hands)
        geom_ok = enough & ~collide.any(axis=1) & edge_ok.all(axis=1)

        centers = gp[..., :2]
        tang = support_region.tangent_angles(centers, r_suc, active)
        cogs = np.broadcast_to(st.cog_cases[None, :, :2], (N, len(st.cog_cases), 2))
        margin = support_region.signed_margin(cogs, centers, r_suc, active, tang)  # (N, Cc)
        tip_ok = at_least(margin, cfg.physics.tip_margin_min_m)

        d = gp[:, None, :, :2] - st.cog_cases[None, :, None, :2]  # (N, Cc, 3, 2)
        w = st.w_red  # (Cc, L, 3)
        # a candidate whose geometry fails is infeasible with v = 1 whatever its loads do: its
        # contact demands are not needed outside the detailed report (they are most of the cost)
        rows = np.arange(N) if detail else np.nonzero(geom_ok)[0]
        alloc = self._contact_demands(rows, N, d, active, r_suc, f_cap, w)
        f, force_ok = alloc["f"], alloc["force_ok"]        # (N, Cc, L, 3), (N, Cc, L)
        mu_abs = np.abs(st.t_op)[None, :] / np.maximum(n_act, 1)[:, None]  # (N, L) per active hand
        t_lim = np.where(active, t_cap, np.inf).min(axis=1)  # (N,) weakest active hand
        torsion_ok = at_most(mu_abs, t_lim[:, None])  # (N, L)
        ops_ok = force_ok & torsion_ok[:, None, :]
        slip_ok = None
        if cfg.physics.slip:
            # the shear of each load case against friction on the normal force plus suction
            shear = np.hypot(st.wrench[..., 0], st.wrench[..., 1])[None]            # (1, Cc, L)
            cap = directional_limits.shear_capacity(f, f_cap[:, None, None, :], self.friction[mdl][:, None, None, :],
                                                    active[:, None, None, :])
            slip_ok = at_most(shear, cap)
            ops_ok = ops_ok & slip_ok
        case_ok = ops_ok & tip_ok[:, :, None] & geom_ok[:, None, None]
        r_stab = case_ok.mean(axis=(1, 2))
        nominal_ok = ops_ok[:, 0, :]
        h = geom_ok & tip_ok[:, 0] & nominal_ok.all(axis=1)

        act_f = active.astype(float)
        n_div = np.maximum(n_act, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            # a demand over a zero capacity (a weak seal at factor 0, repair.weak_hands) is a full
            # utilisation, no demand on it none: 0 / 0 would make Q NaN for every such layout
            t_util = (_ratio(np.maximum(-f[:, 0], 0.0).max(axis=1), f_cap) * act_f).max(axis=1)
            q_util = np.where(n_act > 0, _ratio(mu_abs.max(axis=1), t_lim), 0.0)
            # where the discs carry a moment: how much of their bending capacity it takes
            b_util = np.where(alloc["bending"][:, 0] > 0, alloc["bending"][:, 0] / alloc["bending_cap"][:, 0],
                              0.0).max(axis=(1, 2))
        i_force = np.clip(np.maximum(np.maximum(t_util, q_util), np.nan_to_num(b_util, posinf=1.0)), 0.0, 1.0)
        red = surf.red_frac[mdl, idx]
        p_red = (red * act_f).sum(axis=1) / n_div
        mnorm = np.clip(d_edge / cfg.quality.d_norm_m, 0.0, 1.0)
        u_margin = (mnorm * act_f).sum(axis=1) / n_div
        # the support area only matters where the stage is feasible (Q = 0 elsewhere)
        area = np.zeros(N)
        need = h | detail
        if need.any():
            area[need] = support_region.hull_area(centers[need], r_suc[need], active[need], tang[need])
        u_area = np.clip(area / st.area_ref, 0.0, 1.0) if st.area_ref > 0 else np.zeros(N)
        comps = scores.stage_score_components(i_force, p_red, u_margin, u_area, r_stab, cfg.quality)
        B, Q = scores.stage_quality(h, comps, cfg.quality.eta_q)

        ob = cfg.objective
        shortfall = np.clip((cfg.physics.tip_margin_min_m - margin[:, 0]) / ob.stability_norm_m, 0.0, 1.0)
        # the paper's "fraction of failed operation-load cases": the operations only; the
        # gravity-only case counts where the stage has no operation (it is then its one load)
        op_fail = 1.0 - (nominal_ok[:, 1:].mean(axis=1) if nominal_ok.shape[1] > 1 else nominal_ok[:, 0])
        mean_margin = (mnorm * act_f).mean(axis=1)
        v = scores.violation_degree(~geom_ok, shortfall, op_fail, mean_margin, ob.violation_weights)
        v = np.where(h, 0.0, v)  # the violation degree is assigned to infeasible candidates only
        out = dict(h=h, Q=Q, v=v, n_active=n_act, tip_margin=margin[:, 0], r_stab=r_stab, d_edge=np.where(mapped, d_edge, 0.0),
                   mapped=mapped, active=active, gp=gp, geom_ok=geom_ok, mnorm=np.where(mapped, mnorm, 0.0))
        if detail:
            out.update(dict(idx=idx, dist=dist, cov=cov, collide=collide, gaps=gaps, edge_ok=edge_ok, enough=enough,
                            margin=margin, area=area, tip_ok=tip_ok, f=f, mu=(-st.t_op[None, :, None] / n_div[:, None, None]) * act_f[:, None, :] + 0.0,
                            force_ok=force_ok, slip_ok=slip_ok, bending=alloc["bending"],
                            bending_cap=alloc["bending_cap"], moments=alloc["moments"], use_disc=alloc["use_disc"], torsion_ok=torsion_ok, f_cap=f_cap, t_cap=t_cap, i_force=i_force,
                            p_red=p_red, red=red, u_margin=u_margin, u_area=u_area, B=B, comps=comps, shortfall=shortfall,
                            op_fail=op_fail, mean_margin=mean_margin, r_suc=r_suc, r_phy=r_phy))
        return out

    def _contact_demands(self, rows, N, d, active, r_suc, f_cap, w) -> Dict[str, np.ndarray]:
        """:func:`allocation.contact_demands` of the candidates ``rows`` of N; the others read as
        not computed: no force, no load case passing."""
        d, active = d[rows], active[rows]
        act_b = np.broadcast_to(active[:, None, :], d.shape[:-1])
        P = allocation.min_norm_pinv(d[..., 0], d[..., 1], act_b, self.config.physics.det_tol_m2)  # (n, Cc, 3, 3)
        part = allocation.contact_demands(P, d[..., 0], d[..., 1], active, r_suc[rows], f_cap[rows], w)
        if len(rows) == N:
            return part
        fill = dict(f=0.0, force_ok=False, use_disc=False, bending=0.0, bending_cap=np.inf,
                    moments=0.0)
        out = {}
        for key, value in part.items():
            full = np.full((N,) + value.shape[1:], fill[key], dtype=value.dtype)
            full[rows] = value
            out[key] = full
        return out

    # ------------------------------------------------------------------ batch
    def evaluate_batch(self, positions: np.ndarray, models: np.ndarray,
                       weights: Union[None, str, Sequence[float], ObjectiveWeights] = None,
                       chunk: int = 4096) -> BatchEvaluation:
        """Evaluate N candidates over all stages.

        Args:
            positions: (N, 3, 3) hand positions [m, object frame] (z is ignored: heights come from
                each stage's candidate point).
            models: (N, 3) integer model indices into ``self.models``.
            weights: objective weight preset name (``"J1"``..``"J10"``, default from the config:
                ``"J4"``), an explicit ``(w_C, w_mean_C, w_worst_Q)``, or an ObjectiveWeights.
            chunk: candidates per numpy pass (bounds memory).

        Returns:
            :class:`BatchEvaluation`.
        """
        pos, mdl = self._check(positions, models)
        w = self.config.objective.weights(weights)
        N, S = len(pos), self.n_stages
        h = np.zeros((N, S), bool)
        Q = np.zeros((N, S))
        v = np.zeros((N, S))
        n_act = np.zeros((N, S), np.int64)
        tip = np.zeros((N, S))
        rs = np.zeros((N, S))
        d_edge0 = np.zeros((N, 3))
        mapped0 = np.full((N, 3, 3), np.nan)
        valid0 = np.zeros((N, 3), bool)
        geom0 = np.zeros(N, bool)
        mmin0 = np.zeros(N)
        for a in range(0, N, chunk):
            b = min(N, a + chunk)
            for s in range(S):
                r = self._stage(s, pos[a:b], mdl[a:b])
                h[a:b, s], Q[a:b, s], v[a:b, s] = r["h"], r["Q"], r["v"]
                n_act[a:b, s], tip[a:b, s], rs[a:b, s] = r["n_active"], r["tip_margin"], r["r_stab"]
                if s == 0:
                    d_edge0[a:b] = r["d_edge"]
                    mapped0[a:b] = np.where(r["mapped"][..., None], r["gp"], np.nan)
                    valid0[a:b] = r["active"]
                    geom0[a:b] = r["geom_ok"]
                    mmin0[a:b] = r["mnorm"].min(axis=1)
        seq = scores.sequence_scores(h, Q, v, self.config.objective.beta, self.config.objective.gamma_q, w)
        proxy = (valid0.mean(axis=1) + geom0 + mmin0) / 3.0
        return BatchEvaluation([st.name for st in self.stages], w, Q, h, v, seq.c, n_act, tip, rs, seq.C, seq.Q_rob,
                               seq.Q, seq.J, d_edge0, mapped0, valid0, geom0, mmin0, proxy)

    # ------------------------------------------------------------------ a subset of stages
    @staticmethod
    def _scale(capacity_scale, n: int) -> Optional[np.ndarray]:
        if capacity_scale is None:
            return None
        sc = np.asarray(capacity_scale, float)
        if sc.shape == (3, 2):
            sc = np.broadcast_to(sc, (n, 3, 2))
        if sc.shape != (n, 3, 2) or not np.isfinite(sc).all() or (sc < 0).any():
            raise LayoutError(f"capacity_scale must be finite factors >= 0 of shape (3, 2) or ({n}, 3, 2), "
                              f"got shape {sc.shape}")
        return sc

    def evaluate_stages(self, positions: np.ndarray, models: np.ndarray, stages: Sequence[int],
                        weights: Union[None, str, Sequence[float], ObjectiveWeights] = None,
                        capacity_scale: Optional[np.ndarray] = None, chunk: int = 4096) -> "StageSetEvaluation":
        """Evaluate N candidates over the given stages only (e.g. those still to come in a repair);
        the sequence scores C, Q_rob, Q, J aggregate those stages alone.

        Args:
            positions, models, weights, chunk: as in :meth:`evaluate_batch`.
            stages: stage indices, each once.
            capacity_scale: (N, 3, 2) or (3, 2) factors >= 0 on each hand's suction force
                (F_suc) and torsion capacity (T_suc): a weakened seal; None = 1.
        """
        pos, mdl = self._check(positions, models)
        stages = [int(s) for s in stages]
        if not stages or len(set(stages)) != len(stages) or not all(0 <= s < self.n_stages for s in stages):
            raise LayoutError(f"stages must be distinct indices in [0, {self.n_stages - 1}], got {stages}")
        N = len(pos)
        sc = self._scale(capacity_scale, N)
        w = self.config.objective.weights(weights)
        h = np.zeros((N, len(stages)), bool)
        Q = np.zeros((N, len(stages)))
        v = np.zeros((N, len(stages)))
        for a in range(0, N, chunk):
            b = min(N, a + chunk)
            for j, s in enumerate(stages):
                r = self._stage(s, pos[a:b], mdl[a:b], capacity_scale=None if sc is None else sc[a:b])
                h[a:b, j], Q[a:b, j], v[a:b, j] = r["h"], r["Q"], r["v"]
        seq = scores.sequence_scores(h, Q, v, self.config.objective.beta, self.config.objective.gamma_q, w)
        return StageSetEvaluation(stages, w, h, Q, v, seq.C, seq.Q_rob, seq.Q, seq.J)

    # ------------------------------------------------------------------ one layout, detailed
    def evaluate_layout(self, positions: np.ndarray, models: Sequence[Union[int, str]],
                        weights: Union[None, str, Sequence[float], ObjectiveWeights] = None,
                        hand_ids: Sequence[int] = (1, 2, 3),
                        capacity_scale: Optional[np.ndarray] = None) -> "LayoutReport":
        """Detailed report of one layout (used by the CLI).

        Args:
            positions: (3, 3) hand positions [m]; models: 3 model indices or names; weights: as in
                :meth:`evaluate_batch`; hand_ids: the module ids of the three hands;
                capacity_scale: (3, 2) factors on each hand's suction force and torsion capacity
                (as in :meth:`evaluate_stages`; None = 1).
        """
        mdl = []
        for mm in models:
            if isinstance(mm, str):
                try:
                    mdl.append(self.models.index(mm))
                except KeyError as exc:
                    raise LayoutError(str(exc.args[0])) from None
            else:
                mdl.append(int(mm))
        pos, mdl_a = self._check(np.asarray(positions, float)[None], np.asarray(mdl)[None])
        w = self.config.objective.weights(weights)
        cfg = self.config
        stage_reports = []
        hs, Qs, vs = [], [], []
        for s, st in enumerate(self.stages):
            r = self._stage(s, pos, mdl_a, detail=True, capacity_scale=self._scale(capacity_scale, 1))
            stage_reports.append(self._stage_report(st, r, pos[0], mdl_a[0], list(hand_ids)))
            hs.append(r["h"][0]); Qs.append(r["Q"][0]); vs.append(r["v"][0])
        seq = scores.sequence_scores(np.array([hs]), np.array([Qs]), np.array([vs]), cfg.objective.beta,
                                     cfg.objective.gamma_q, w)
        for s, rep in enumerate(stage_reports):
            rep.soft_feasibility = float(seq.c[0, s])
        return LayoutReport(warnings=self._height_warnings(pos[0], stage_reports[0], list(hand_ids)),
            product=self.product.name, weights=w.name, weight_triplet=(w.w_c, w.w_mean_c, w.w_worst_q),
            hands=[HandSpec(int(hid), self.models.names[mdl_a[0, i]], [float(x) for x in pos[0, i]])
                   for i, hid in enumerate(hand_ids)],
            stages=stage_reports, C=float(seq.C[0]), Q_rob=float(seq.Q_rob[0]), Q=float(seq.Q[0]), J=float(seq.J[0]),
            all_feasible=bool(all(hs)))

    def _height_warnings(self, pos: np.ndarray, stage0: "StageReport", ids: List[int]) -> List[str]:
        """A layout's z is not used (each stage's surface gives the heights); say so where it
        differs from the stage-0 surface by more than d_map, which points at a layout written in
        another frame or unit."""
        d_map = self.config.surface.d_map_m
        out = []
        for i, hand in enumerate(stage0.hands):
            if hand.mapped_position is None:
                continue
            dz = pos[i, 2] - hand.mapped_position[2]
            if abs(dz) > d_map:
                out.append(f"hand {ids[i]}: z = {pos[i, 2] * 1e3:.1f} mm is {abs(dz) * 1e3:.1f} mm from the stage-0 "
                           f"surface there ({hand.mapped_position[2] * 1e3:.1f} mm; more than d_map = "
                           f"{d_map * 1e3:.1f} mm); z is not used: the heights come from each stage's surface")
        return out

    def _stage_report(self, st: StageData, r: Dict[str, np.ndarray], pos: np.ndarray, mdl: np.ndarray,
                      ids: List[int]) -> "StageReport":
        cfg = self.config
        surf = st.surface
        failed: List[str] = []
        hands = []
        _, near = surf.map_to_good(pos[:, :2], np.inf)
        for i in range(3):
            hid = ids[i]
            mapped = bool(r["mapped"][0, i])
            hands.append(HandStageReport(
                id=hid, model=self.models.names[mdl[i]], mapped=mapped,
                mapped_position=[float(x) for x in r["gp"][0, i]] if mapped else None,
                nearest_candidate_m=float(near[i]), coverage=float(r["cov"][0, i]), active=bool(r["active"][0, i]),
                d_edge_m=float(r["d_edge"][0, i]) if mapped else None, risk_fraction=float(r["red"][0, i]),
                force_capacity_n=float(-r["f_cap"][0, i]), torsion_capacity_nm=float(r["t_cap"][0, i])))
            if not mapped:
                failed.append(f"hand {hid}: no G_s candidate within d_map = {cfg.surface.d_map_m * 1e3:.1f} mm "
                              f"(nearest {near[i] * 1e3:.1f} mm away)")
            elif not r["active"][0, i]:
                failed.append(f"hand {hid}: perimeter coverage {compare(r['cov'][0, i], cfg.surface.cov_min)}")
            elif not r["edge_ok"][0, i]:
                failed.append(f"hand {hid}: boundary margin "
                              f"{compare(r['d_edge'][0, i], cfg.geometry.d_edge_min_m, 1e3, 'mm')}")
        if not r["enough"][0]:
            need = cfg.geometry.min_active_hands_stage0 if st.index == 0 else cfg.geometry.min_active_hands
            failed.append(f"only {int(r['n_active'][0])} active hands (< {need})")
        for p, (i, j) in enumerate(PAIRS):
            if r["collide"][0, p]:
                failed.append(f"hands {ids[i]}-{ids[j]}: spacing short by {-r['gaps'][0, p] * 1e3:.1f} mm "
                              f"(Eq. collision_constraint)")
        margin = r["margin"][0]
        if not r["tip_ok"][0, 0]:
            failed.append(f"tipping: CoG margin {compare(margin[0], cfg.physics.tip_margin_min_m, 1e3, 'mm')}")
        loads = []
        for l, name in enumerate(st.load_names):
            ok = bool(r["force_ok"][0, 0, l] and r["torsion_ok"][0, l])
            if r["slip_ok"] is not None and not r["slip_ok"][0, 0, l]:
                ok = False
                shear = float(np.hypot(st.wrench[0, l, 0], st.wrench[0, l, 1]))
                cap = float(directional_limits.shear_capacity(r["f"][0, 0, l], r["f_cap"][0], self.friction[mdl],
                                                              r["active"][0]))
                failed.append(f"{name}: slip: shear {compare(shear, cap, 1.0, 'N', '>')} "
                              "(sum mu_s (f + F_suc/alpha_sf), physics.slip)")
            disc = bool(r["use_disc"][0, 0, l])
            lh = []
            for i in range(3):
                f_i, b_i, cap_b = r["f"][0, 0, l, i], r["bending"][0, 0, l, i], r["bending_cap"][0, 0, l, i]
                lh.append(LoadHandReport(id=ids[i], force_n=float(f_i), torsion_nm=float(r["mu"][0, l, i]),
                                         bending_nm=float(b_i)))
                if not r["active"][0, i]:
                    continue
                if not at_least(f_i, -r["f_cap"][0, i]):
                    failed.append(f"{name}: hand {ids[i]} tensile demand {compare(f_i, -r['f_cap'][0, i], 1.0, 'N')} "
                                  "(-F_suc/alpha_sf)")
                if disc and not at_most(b_i, cap_b):
                    failed.append(f"{name}: hand {ids[i]} bending {compare(b_i, cap_b, 1.0, 'N*m', '>')} "
                                  "((f + F_suc/alpha_sf) R_suc): a moment the point forces cannot balance "
                                  "exceeds what the suction discs carry")
                if not at_most(abs(r["mu"][0, l, i]), r["t_cap"][0, i]):
                    failed.append(f"{name}: hand {ids[i]} torsion "
                                  f"{compare(abs(r['mu'][0, l, i]), r['t_cap'][0, i], 1.0, 'N*m', '>')} (T_suc)")
            res = allocation.force_residual(r["gp"][0], st.cog, r["active"][0], r["f"][0, 0, l], st.wrench[0, l],
                                            st.t_op[l], r["moments"][0, 0, l])
            loads.append(LoadCaseReport(name=name, kind=st.load_kinds[l], feasible=ok, residual=float(res), hands=lh,
                                        allocation="point forces + disc bending" if disc else "point forces",
                                        point_m=[float(x) for x in st.load_points[l]],
                                        force_n=[float(x) for x in st.load_forces[l]], torque_nm=float(st.t_op[l])))
        comps = {k: float(v[0]) for k, v in r["comps"].items()}
        comps.update(I_force=float(r["i_force"][0]), P_red=float(r["p_red"][0]), U_margin=float(r["u_margin"][0]),
                     U_area=float(r["u_area"][0]), B=float(r["B"][0]), r_stab=float(r["r_stab"][0]))
        return StageReport(
            index=st.index, name=st.name, feasible=bool(r["h"][0]), quality=float(r["Q"][0]),
            violation=float(r["v"][0]), soft_feasibility=1.0,
            active_hands=[ids[i] for i in range(3) if r["active"][0, i]],
            tipping_margin_m=float(margin[0]), tipping_margin_cases_m=[float(x) for x in margin[1:]],
            hull_area_m2=float(r["area"][0]), mass_kg=st.mass, cog_m=[float(x) for x in st.cog],
            components=comps, hands=hands, loads=loads, failed_checks=failed)


# ---------------------------------------------------------------------- report dataclasses
@dataclass
class HandSpec:
    id: int
    model: str
    position: List[float]


@dataclass
class HandStageReport:
    id: int
    model: str
    mapped: bool
    mapped_position: Optional[List[float]]
    nearest_candidate_m: float
    coverage: float
    active: bool
    d_edge_m: Optional[float]
    risk_fraction: float
    force_capacity_n: float      # -F_suc / alpha_sf (lowest allowed f_i)
    torsion_capacity_nm: float   # T_suc


@dataclass
class LoadHandReport:
    id: int
    force_n: float     # f*_i (+ = pushes the object up; - = tensile, held by suction)
    torsion_nm: float  # mu*_i about +z
    bending_nm: float = 0.0  # moment the suction disc carries where the point forces cannot


@dataclass
class LoadCaseReport:
    name: str
    kind: str
    feasible: bool
    residual: float
    hands: List[LoadHandReport]
    allocation: str
    point_m: List[float]
    force_n: List[float]
    torque_nm: float


@dataclass
class StageReport:
    index: int
    name: str
    feasible: bool
    quality: float
    violation: float
    soft_feasibility: float
    active_hands: List[int]
    tipping_margin_m: float
    tipping_margin_cases_m: List[float]
    hull_area_m2: float
    mass_kg: float
    cog_m: List[float]
    components: Dict[str, float]
    hands: List[HandStageReport]
    loads: List[LoadCaseReport]
    failed_checks: List[str]


@dataclass
class LayoutReport:
    """Detailed evaluation of one layout; :meth:`to_dict` gives the CLI's JSON."""

    product: str
    weights: str
    weight_triplet: Tuple[float, float, float]
    hands: List[HandSpec]
    stages: List[StageReport]
    C: float
    Q_rob: float
    Q: float
    J: float
    all_feasible: bool
    warnings: List[str] = field(default_factory=list)

    def to_dict(self) -> Dict[str, Any]:
        def clean(o):
            if isinstance(o, float) and not np.isfinite(o):
                return None
            if isinstance(o, dict):
                return {k: clean(v) for k, v in o.items()}
            if isinstance(o, (list, tuple)):
                return [clean(v) for v in o]
            return o
        return clean(asdict(self))
