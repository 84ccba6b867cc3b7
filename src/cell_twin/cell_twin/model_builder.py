"""Specs -> MuJoCo model (MJCF text) plus an index of the ids the twin needs.

Model layout (world = robot table, z up):

- ``fixture``: child of the world with no joint (worktable assembly and height modules, lumped
  mass). It carries the site ``ft_sensor`` at the DynPick pose with a MuJoCo ``force`` and ``torque``
  sensor: they read the wrench the robot table exerts on the fixture through the sensor.
- ``hand<i>_pad`` (one per hand): child of ``fixture`` at the planned pad position, with joints
  slide x/y/z (lateral and axial compliance) and hinge x/y/z (bending and torsion compliance), each a
  spring-damper with travel limits. The pad touches the product through ``ring_spheres`` small spheres
  on the circle of radius ``r_suc`` (a finite contact, as the planner's suction circles).
- ``object``: free body of the stage without its removable component; mass, CoG as given; inertia from
  the stage mesh (its convex hull when the mesh is not watertight) scaled to the mass and used about
  the CoG. Its contact geometry: at each hand a thin box "patch" at the height of the mesh's underside
  straight above the hand's axis (ray cast), and the convex hull (touches only the worktable).
- ``component`` (when the stage has one): free body welded to ``object`` (equality ``attach``).
- ``tool``: mocap body (kinematic), welded to ``object`` or ``component`` when grasping.
- equalities: ``seal<i>`` (pad <-> object, the suction), ``place`` (object held at its placement
  pose during placement), ``grasp_object``, ``grasp_component``, ``attach``.

Collision filtering by contype/conaffinity bits: pad ring spheres touch only patches, the hull only
the worktable. While a hand is sealed its ring spheres' contype is 0 (the weld carries the whole
interface wrench); unsealing switches them back on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import mujoco
import numpy as np
import trimesh

from .errors import TwinModelError, TwinSpecError
from .spec import CellGeometry, HandSpec, RemovableComponent, StageSpec, TwinConfig, _as_list

PAD_JOINTS = ("x", "y", "z", "rx", "ry", "rz")
PATCH_HALF_THICKNESS_M = 0.001
BIT_PAD = 2                 # contype of the pad ring spheres (switched off while the hand is sealed)
BIT_HULL = 4                # contype of the product's convex hull (touches only the worktable)
ROT_REF_RADIUS_M = 0.03     # lever used to turn a hand's mass share into a rotational inertia share


# --------------------------------------------------------------------------------------------------
# mesh helpers
# --------------------------------------------------------------------------------------------------
def vertical_hits(mesh: trimesh.Trimesh, xy: Sequence[float]) -> np.ndarray:
    """Heights z where the vertical line through ``xy`` (object frame) crosses the mesh surface.

    Plain barycentric test on the triangles' xy projection (no spatial index needed).
    """
    tri = mesh.triangles                      # (F, 3, 3)
    x, y = float(xy[0]), float(xy[1])
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0 = b[:, :2] - a[:, :2]
    v1 = c[:, :2] - a[:, :2]
    v2 = np.array([x, y]) - a[:, :2]
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-15
    den = np.where(ok, den, 1.0)
    u = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    v = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    eps = 1e-9
    inside = ok & (u >= -eps) & (v >= -eps) & (u + v <= 1.0 + eps)
    z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2])
    return np.sort(z[inside])


def underside_z(mesh: trimesh.Trimesh, xy: Sequence[float]) -> Optional[float]:
    """Height of the mesh's lowest surface straight above ``xy`` (object frame), or ``None``.

    The surface a pad at ``xy`` meets when it pushes up from below.
    """
    z = vertical_hits(mesh, xy)
    return float(z[0]) if z.size else None


def topside_z(mesh: trimesh.Trimesh, xy: Sequence[float]) -> Optional[float]:
    """Height of the mesh's highest surface at ``xy`` (object frame), or ``None`` (a grasp/push point)."""
    z = vertical_hits(mesh, xy)
    return float(z[-1]) if z.size else None


def snap_to_surface(hands: Sequence[HandSpec], stage: StageSpec) -> List[HandSpec]:
    """Copies of ``hands`` whose pad height (position z) is the stage's underside above each hand.

    For layouts whose z is not the contact height. A hand with no surface above it keeps its z.
    """
    out = []
    for h in hands:
        z = underside_z(stage.mesh, h.position_obj[:2])
        fields = {k: getattr(h, k) for k in h.__dataclass_fields__ if k != "config"}
        if z is not None:
            fields["position_obj"] = np.array([h.position_obj[0], h.position_obj[1], z])
        out.append(HandSpec(**fields))
    return out


def inertia_for(mesh: Optional[trimesh.Trimesh], mass_kg: float, fallback_radius_m: float = 0.01) -> np.ndarray:
    """3x3 inertia (kg m^2) of ``mass_kg`` distributed like a uniform-density ``mesh``, about its CoG.

    Non-watertight meshes use their convex hull; ``None`` gives a solid sphere of ``fallback_radius_m``.
    The result is made safely positive definite (MuJoCo rejects near-degenerate inertias).
    """
    if mesh is None:
        inertia = np.eye(3) * 0.4 * mass_kg * fallback_radius_m ** 2
    else:
        solid = mesh if (mesh.is_watertight and mesh.volume > 1e-12) else mesh.convex_hull
        if not (solid.volume > 1e-12):
            raise TwinSpecError("mesh", "<mesh>", "mesh (and its convex hull) has no volume")
        inertia = np.asarray(solid.moment_inertia, dtype=float) * (mass_kg / float(solid.mass))
    inertia = 0.5 * (inertia + inertia.T)
    w, v = np.linalg.eigh(inertia)
    floor = max(1e-9, 1e-3 * float(np.max(w)))
    w = np.maximum(w, floor)
    # MuJoCo checks the triangle inequality on the principal moments
    w = np.sort(w)
    if w[0] + w[1] < w[2]:
        w[0] = w[1] = 0.5 * w[2] + 1e-12
    return (v @ np.diag(w) @ v.T) if mesh is not None else np.diag(w)


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _yaw_rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _full_inertia(i3: np.ndarray) -> str:
    return _fmt([i3[0, 0], i3[1, 1], i3[2, 2], i3[0, 1], i3[0, 2], i3[1, 2]])


# --------------------------------------------------------------------------------------------------
# index
# --------------------------------------------------------------------------------------------------
@dataclass
class HandIndex:
    """Ids and geometry of one hand in the compiled model."""

    spec: HandSpec
    pad_body: int
    qpos_adr: np.ndarray          # (6,) x, y, z, rx, ry, rz
    dof_adr: np.ndarray           # (6,)
    ring_geoms: np.ndarray
    patch_geom: int               # -1 when the stage has no surface above the hand
    surface_z_obj: Optional[float]
    seal_eq: int
    pad_rest_world: np.ndarray    # (3,) pad top at zero spring deflection
    axial_spring_n_per_m: float


@dataclass
class ModelIndex:
    """Everything :class:`cell_twin.twin.CellTwin` looks up in the compiled model."""

    fixture_body: int
    object_body: int
    object_qadr: int
    object_dadr: int
    component_body: int           # -1 when none
    component_qadr: int
    component_dadr: int
    tool_body: int
    tool_mocap: int
    eq_place: int
    eq_grasp_object: int
    eq_grasp_component: int       # -1 when none
    eq_attach: int                # -1 when none
    sensor_force_adr: int
    sensor_torque_adr: int
    sensor_site: int
    hands: List[HandIndex]
    geom_hand: np.ndarray         # (ngeom,) hand list index of each pad geom, -1 otherwise
    object_pos0: np.ndarray
    object_quat0: np.ndarray
    object_mass_kg: float
    object_cog_obj: np.ndarray
    component_mass_kg: float
    total_mass_kg: float          # fixture + pads + object (+ component): the static sensor Fz / g


@dataclass
class BuiltModel:
    xml: str
    model: mujoco.MjModel
    index: ModelIndex


# --------------------------------------------------------------------------------------------------
# builder: build_model runs the steps below in order; each step writes one part of the MJCF. The
# order of the lines (and so of bodies, geoms and equalities) is the model's id order, which the
# index relies on: keep it when changing a step.
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Placement:
    """Where the object frame is: nominal (from the geometry; it fixes the fixture and the hands)
    and actual (the object body's pose, ``object_pose`` when given)."""

    rot: np.ndarray               # (3, 3) nominal object frame -> world (yaw only)
    quat0: np.ndarray             # (4,) the same as w, x, y, z
    pos0: np.ndarray              # (3,) nominal object frame origin, world
    obj_pos: np.ndarray           # (3,) the object body's position, world
    obj_quat: np.ndarray          # (4,) the object body's orientation


def _placement(geometry: CellGeometry, hands: List[HandSpec],
               object_pose: Optional[Tuple[np.ndarray, np.ndarray]]) -> _Placement:
    """Nominal object placement (fixes the hands) and the object body's pose."""
    rot = _yaw_rot(geometry.object_yaw_rad)
    quat0 = geometry.object_quat_world()
    low = min(float(h.position_obj[2]) for h in hands)
    if geometry.object_z_world is None:
        oz = geometry.worktable_top_z_m + geometry.module_height_m - low
    else:
        oz = geometry.object_z_world
    pos0 = np.array([geometry.object_xy_world[0], geometry.object_xy_world[1], oz])
    if object_pose is None:
        obj_pos, obj_quat = pos0, quat0
    else:
        obj_pos = np.asarray(object_pose[0], float)
        obj_quat = np.asarray(object_pose[1], float)
    return _Placement(rot=rot, quat0=quat0, pos0=pos0, obj_pos=obj_pos, obj_quat=obj_quat)


def _hand_xml(k: int, h: HandSpec, top_w: np.ndarray, module_len: float, geometry: CellGeometry,
              config: TwinConfig, quat0: np.ndarray, load_share_kg: float, mu: float) -> List[str]:
    """Hand ``k`` under the fixture: its height module (visual) and its pad body, with the six
    spring-damper joints (damped at ``hand.damping_ratio`` for the pad plus ``load_share_kg`` of
    product) and the ring of contact spheres on the suction circle, whose friction is ``mu``
    (:meth:`StageSpec.pad_friction`)."""
    con, hd = config.contact, config.hand_defaults
    share = h.pad_mass_kg + load_share_kg
    ishare = h.pad_mass_kg * h.r_phy_m ** 2 / 4.0 + load_share_kg * ROT_REF_RADIUS_M ** 2
    z = h.damping_ratio
    c_ax = 2 * z * math.sqrt(h.axial_stiffness_n_per_m * share)
    c_lat = 2 * z * math.sqrt(h.lateral_stiffness_n_per_m * share)
    c_b = 2 * z * math.sqrt(h.bending_stiffness_nm_per_rad * ishare)
    c_t = 2 * z * math.sqrt(h.torsional_stiffness_nm_per_rad * ishare)
    r_s = min(0.002, h.r_suc_m / 3.0)
    ip = h.pad_mass_kg * h.r_phy_m ** 2
    lines = [f'<geom name="hand{k}_module" type="cylinder" '
             f'pos="{_fmt([top_w[0], top_w[1], geometry.worktable_top_z_m + 0.5 * module_len])}" '
             f'size="{max(h.r_phy_m, 0.01):.6g} {0.5 * module_len:.6g}" rgba="0.3 0.3 0.35 1" group="1"/>']
    body = [f'<body name="hand{k}_pad" pos="{_fmt(top_w)}" quat="{_fmt(quat0)}">',
            f'<inertial pos="0 0 -0.005" mass="{h.pad_mass_kg:.9g}" '
            f'diaginertia="{ip / 4:.9g} {ip / 4:.9g} {ip / 2:.9g}"/>']
    lat, tilt = hd.lateral_travel_m, hd.tilt_travel_rad
    for jn, (jtype, axis, k_s, c_s, rng, arm) in zip(PAD_JOINTS, [
        ("slide", "1 0 0", h.lateral_stiffness_n_per_m, c_lat, (-lat, lat), 0.005),
        ("slide", "0 1 0", h.lateral_stiffness_n_per_m, c_lat, (-lat, lat), 0.005),
        ("slide", "0 0 1", h.axial_stiffness_n_per_m, c_ax, (-hd.stroke_down_m, hd.stroke_up_m), 0.005),
        ("hinge", "1 0 0", h.bending_stiffness_nm_per_rad, c_b, (-tilt, tilt), 1e-5),
        ("hinge", "0 1 0", h.bending_stiffness_nm_per_rad, c_b, (-tilt, tilt), 1e-5),
        ("hinge", "0 0 1", h.torsional_stiffness_nm_per_rad, c_t, (-math.pi, math.pi), 1e-5),
    ]):
        body.append(f'<joint name="hand{k}_{jn}" type="{jtype}" axis="{axis}" stiffness="{k_s:.9g}" '
                    f'damping="{c_s:.9g}" armature="{arm:.9g}" limited="true" range="{rng[0]:.9g} {rng[1]:.9g}"/>')
    body.append(f'<geom name="hand{k}_body" type="cylinder" pos="0 0 -0.006" size="{h.r_phy_m:.6g} 0.004" '
                f'rgba="0.2 0.4 0.8 0.6" group="1"/>')
    for j in range(con.ring_spheres):
        a = 2 * math.pi * j / con.ring_spheres
        p = [h.r_suc_m * math.cos(a), h.r_suc_m * math.sin(a), -r_s]
        body.append(f'<geom name="hand{k}_s{j}" type="sphere" pos="{_fmt(p)}" size="{r_s:.6g}" '
                    f'contype="{BIT_PAD}" conaffinity="0" priority="1" condim="3" '
                    f'friction="{mu:.6g} 0.001 0.0001" solref="{_fmt(con.solref)}" '
                    f'solimp="{_fmt(con.solimp)}" rgba="0.1 0.1 0.1 1"/>')
    body.append('</body>')
    lines.extend(body)
    return lines


def _fixture_xml(stage: StageSpec, hands: List[HandSpec], geometry: CellGeometry, config: TwinConfig,
                 place: _Placement, total_product_mass: float
                 ) -> Tuple[List[str], List[str], List[Optional[float]]]:
    """The fixture body's children: lumped inertia, the sensor site, the worktable and every hand.

    Returns:
        (fixture lines, the hands' ``seal<i>`` welds, the surface z above each hand in the object
        frame (``None`` where the stage has no surface above it)).

    Raises:
        TwinSpecError: a pad top leaves no room for a height module above the worktable.
    """
    n = len(hands)
    mesh = stage.mesh
    table_thick = geometry.worktable_size_m[2]
    table_center = np.array([place.pos0[0], place.pos0[1], geometry.worktable_top_z_m - 0.5 * table_thick])
    fixture = []
    fixture.append(f'<inertial pos="{_fmt(table_center)}" mass="{geometry.fixture_mass_kg:.9g}" '
                   f'diaginertia="0.05 0.05 0.1"/>')
    fixture.append(f'<site name="ft_sensor" pos="{_fmt(geometry.sensor_pos_world)}" '
                   f'quat="{_fmt(geometry.sensor_quat_world)}" size="0.02"/>')
    wf = config.contact.worktable_friction
    fixture.append(f'<geom name="worktable" type="box" pos="{_fmt(table_center)}" '
                   f'size="{_fmt(0.5 * geometry.worktable_size_m)}" contype="0" conaffinity="{BIT_HULL}" '
                   f'priority="1" condim="3" friction="{wf:.6g} 0.001 0.0001" rgba="0.6 0.6 0.65 1"/>')
    seals = []
    surfaces = []
    for k, h in enumerate(hands):
        top_w = place.pos0 + place.rot @ h.position_obj
        module_len = top_w[2] - 0.01 - geometry.worktable_top_z_m
        if module_len < 0.005:
            raise TwinSpecError(f"hands[{h.id}].position_obj", h.position_obj.tolist(),
                                f"pad top at z = {top_w[2]:.4f} m leaves no room for a height module above "
                                f"the worktable top (z = {geometry.worktable_top_z_m} m)")
        sz = underside_z(mesh, h.position_obj[:2])
        surfaces.append(sz)
        fixture.extend(_hand_xml(k, h, top_w, module_len, geometry, config, place.quat0, total_product_mass / n,
                                  stage.pad_friction(h)))
        anchor = [h.position_obj[0], h.position_obj[1], sz if sz is not None else h.position_obj[2]]
        seals.append(f'<weld name="seal{k}" body1="hand{k}_pad" body2="object" anchor="{_fmt(anchor)}" '
                     f'solref="{_fmt(config.seal.solref)}" solimp="{_fmt(config.seal.solimp)}" active="false"/>')
    return fixture, seals, surfaces


def _object_xml(mesh: trimesh.Trimesh, body_mass: float, body_cog: np.ndarray, hands: List[HandSpec],
                surfaces: List[Optional[float]], config: TwinConfig, place: _Placement) -> List[str]:
    """The ``object`` free body: mass and CoG as given, the mesh's inertia, the convex hull (meets
    the worktable only) and a thin contact patch where each hand meets the surface."""
    con = config.contact
    inert = inertia_for(mesh, body_mass)
    obj = [f'<body name="object" pos="{_fmt(place.obj_pos)}" quat="{_fmt(place.obj_quat)}">',
           '<freejoint name="object_free"/>',
           f'<inertial pos="{_fmt(body_cog)}" mass="{body_mass:.9g}" fullinertia="{_full_inertia(inert)}"/>',
           f'<geom name="object_hull" type="mesh" mesh="object_hull" contype="{BIT_HULL}" conaffinity="0" '
           f'rgba="0.8 0.6 0.3 0.5"/>']
    for k, h in enumerate(hands):
        sz = surfaces[k]
        if sz is None:
            continue
        half = h.r_phy_m + con.patch_margin_m
        obj.append(f'<geom name="patch{k}" type="box" '
                   f'pos="{_fmt([h.position_obj[0], h.position_obj[1], sz + PATCH_HALF_THICKNESS_M])}" '
                   f'size="{half:.6g} {half:.6g} {PATCH_HALF_THICKNESS_M:.6g}" contype="0" '
                   f'conaffinity="{BIT_PAD}" friction="0 0 0" rgba="0.9 0.2 0.2 0.4"/>')
    obj.append('</body>')
    return obj


def _component_xml(comp: RemovableComponent, config: TwinConfig, place: _Placement
                   ) -> Tuple[List[str], List[str]]:
    """The removable ``component``: a free body welded to the object (``attach``) that the tool can
    grasp (``grasp_component``). Returns (world lines, equality lines)."""
    ci = inertia_for(comp.mesh, comp.mass_kg)
    world = [f'<body name="component" pos="{_fmt(place.obj_pos)}" quat="{_fmt(place.obj_quat)}">',
             '<freejoint name="component_free"/>',
             f'<inertial pos="{_fmt(comp.cog_obj)}" mass="{comp.mass_kg:.9g}" '
             f'fullinertia="{_full_inertia(ci)}"/>',
             f'<site name="component_grasp" pos="{_fmt(comp.grasp_point_obj)}" size="0.005"/>',
             '</body>']
    equal = [f'<weld name="attach" body1="object" body2="component" anchor="{_fmt(comp.cog_obj)}" '
             f'solref="{_fmt(config.attach.solref)}" solimp="{_fmt(config.attach.solimp)}"/>',
             f'<weld name="grasp_component" body1="tool" body2="component" '
             f'solref="{_fmt(config.grip.solref)}" solimp="{_fmt(config.grip.solimp)}" active="false"/>']
    return world, equal


def _tool_xml(geometry: CellGeometry, config: TwinConfig, place: _Placement) -> Tuple[List[str], List[str]]:
    """The mocap ``tool`` parked above the object, its ``grasp_object`` weld, and the ``place``
    weld that holds the object during placement. Returns (world lines, equality lines)."""
    tool_pos = place.pos0 + np.array([0.0, 0.0, geometry.tool_park_height_m])
    world = [f'<body name="tool" mocap="true" pos="{_fmt(tool_pos)}" quat="0 1 0 0">'
             f'<site name="tcp" size="0.005"/></body>']
    equal = [f'<weld name="grasp_object" body1="tool" body2="object" solref="{_fmt(config.grip.solref)}" '
             f'solimp="{_fmt(config.grip.solimp)}" torquescale="{config.grip.torquescale:.9g}" active="false"/>',
             f'<weld name="place" body1="object" solref="{_fmt(config.seal.solref)}" '
             f'solimp="{_fmt(config.seal.solimp)}"/>']
    return world, equal


def _mjcf(config: TwinConfig, assets: List[str], fixture: List[str], world: List[str],
          equal: List[str]) -> str:
    """The MJCF document: compiler, solver options, the parts, and the F/T sensor."""
    sim = config.sim
    g = sim.gravity_m_s2
    return "\n".join([
        '<mujoco model="cell_twin">',
        '<compiler angle="radian" inertiafromgeom="false"/>',
        f'<option timestep="{sim.timestep_s:.9g}" gravity="0 0 {-g:.9g}" integrator="implicitfast" '
        f'jacobian="dense" cone="pyramidal"/>',
        '<default><geom contype="0" conaffinity="0"/></default>',
        '<asset>', *assets, '</asset>',
        '<worldbody>',
        '<body name="fixture">', *fixture, '</body>',
        *world,
        '</worldbody>',
        '<equality>', *equal, '</equality>',
        '<sensor><force name="ft_force" site="ft_sensor"/><torque name="ft_torque" site="ft_sensor"/></sensor>',
        '</mujoco>',
    ])


def _compile(xml: str, stage: StageSpec) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise TwinModelError(f"MuJoCo rejected the cell model for stage '{stage.name}': {exc}") from None


def _index(model: mujoco.MjModel, hands: List[HandSpec], surfaces: List[Optional[float]],
           comp: Optional[RemovableComponent], config: TwinConfig, geometry: CellGeometry,
           place: _Placement, body_mass: float, body_cog: np.ndarray, total_product_mass: float) -> ModelIndex:
    """Look up, by name, every id :class:`~cell_twin.twin.CellTwin` needs in the compiled model."""
    con = config.contact

    def _id(kind, name):
        return mujoco.mj_name2id(model, kind, name)

    B, J, G, E, S, SE = (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM,
                         mujoco.mjtObj.mjOBJ_EQUALITY, mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_SENSOR)
    geom_hand = -np.ones(model.ngeom, dtype=int)
    hidx = []
    pad_mass_sum = 0.0              # summed in hand order (not sum(): Python 3.12 compensates, bits differ)
    for k, h in enumerate(hands):
        pad_mass_sum += h.pad_mass_kg
        jids = [_id(J, f"hand{k}_{jn}") for jn in PAD_JOINTS]
        ring = np.array([_id(G, f"hand{k}_s{j}") for j in range(con.ring_spheres)], dtype=int)
        geom_hand[ring] = k
        hidx.append(HandIndex(
            spec=h, pad_body=_id(B, f"hand{k}_pad"),
            qpos_adr=np.array([model.jnt_qposadr[j] for j in jids]),
            dof_adr=np.array([model.jnt_dofadr[j] for j in jids]),
            ring_geoms=ring, patch_geom=_id(G, f"patch{k}") if surfaces[k] is not None else -1,
            surface_z_obj=surfaces[k], seal_eq=_id(E, f"seal{k}"),
            pad_rest_world=place.pos0 + place.rot @ h.position_obj,
            axial_spring_n_per_m=h.axial_stiffness_n_per_m))
    obj_body = _id(B, "object")
    obj_j = model.body_jntadr[obj_body]
    comp_body = _id(B, "component") if comp is not None else -1
    comp_j = model.body_jntadr[comp_body] if comp is not None else -1
    tool_body = _id(B, "tool")
    fs, ts = _id(SE, "ft_force"), _id(SE, "ft_torque")
    return ModelIndex(
        fixture_body=_id(B, "fixture"), object_body=obj_body,
        object_qadr=int(model.jnt_qposadr[obj_j]), object_dadr=int(model.jnt_dofadr[obj_j]),
        component_body=comp_body,
        component_qadr=int(model.jnt_qposadr[comp_j]) if comp is not None else -1,
        component_dadr=int(model.jnt_dofadr[comp_j]) if comp is not None else -1,
        tool_body=tool_body, tool_mocap=int(model.body_mocapid[tool_body]),
        eq_place=_id(E, "place"), eq_grasp_object=_id(E, "grasp_object"),
        eq_grasp_component=_id(E, "grasp_component") if comp is not None else -1,
        eq_attach=_id(E, "attach") if comp is not None else -1,
        sensor_force_adr=int(model.sensor_adr[fs]), sensor_torque_adr=int(model.sensor_adr[ts]),
        sensor_site=_id(S, "ft_sensor"), hands=hidx, geom_hand=geom_hand,
        object_pos0=place.pos0, object_quat0=place.quat0, object_mass_kg=body_mass,
        object_cog_obj=np.asarray(body_cog),
        component_mass_kg=comp.mass_kg if comp is not None else 0.0,
        total_mass_kg=geometry.fixture_mass_kg + pad_mass_sum + total_product_mass)


def build_model(stage: StageSpec, hands: Sequence[HandSpec], geometry: Optional[CellGeometry] = None,
                config: Optional[TwinConfig] = None, include_component: bool = True,
                object_pose: Optional[Tuple[np.ndarray, np.ndarray]] = None) -> BuiltModel:
    """Build and compile the cell model.

    Args:
        stage: the product stage.
        hands: the balloon hands (planned positions in the object frame).
        geometry: the cell geometry (default :class:`CellGeometry`).
        config: the twin's constants (default :meth:`TwinConfig.default`).
        include_component: model the stage's removable component as its own body (``False`` once
            it has been removed).
        object_pose: (pos (3,), quat (4,)) of the object frame in the world; default from ``geometry``.
            The hands are placed from the geometry's nominal pose, not from this one, so a rebuild
            for the next stage keeps the fixture where it was.

    Returns:
        :class:`BuiltModel` with the MJCF text, the compiled model and its :class:`ModelIndex`.
    """
    geometry = geometry or CellGeometry()
    config = config or TwinConfig.default()
    hands = _as_list(hands)
    mesh = stage.mesh
    comp = stage.component if include_component else None

    # the object body is the stage without its removable component; the component is its own body
    # (include_component) or gone (removed)
    body_mass, body_cog = stage.rest_mass_and_cog()
    total_product_mass = body_mass + (comp.mass_kg if comp is not None else 0.0)
    place = _placement(geometry, hands, object_pose)

    assets = [f'<mesh name="object_hull" vertex="{_fmt(mesh.convex_hull.vertices)}"/>']
    fixture, equal, surfaces = _fixture_xml(stage, hands, geometry, config, place, total_product_mass)
    world = _object_xml(mesh, body_mass, body_cog, hands, surfaces, config, place)
    if comp is not None:
        comp_world, comp_equal = _component_xml(comp, config, place)
        world.extend(comp_world)
        equal.extend(comp_equal)
    tool_world, tool_equal = _tool_xml(geometry, config, place)
    world.extend(tool_world)
    equal.extend(tool_equal)

    xml = _mjcf(config, assets, fixture, world, equal)
    model = _compile(xml, stage)
    index = _index(model, hands, surfaces, comp, config, geometry, place, body_mass, body_cog,
                   total_product_mass)
    return BuiltModel(xml=xml, model=model, index=index)
