"""Generate the built-in products (meshes + ``product.yaml``) from simple solid primitives.

Run from the package root to regenerate ``products/builtin/*``::

    python -m cell_description.products.generate_meshes [--out DIR]

Both objects are modelled lying in the fixture with their screw axes along +z, in metres, with a
plausible mass budget per component; each stage mesh is the boolean union of the components
still present. Stage mass and CoG are the sums over those components (component CoG = centroid of
its solid, or a stated point for internal parts). The generated files are committed; this script
documents how they were made.

Screwdriver (Panasonic-like cordless screwdriver lying on its side, L-shaped in plan view;
its clamshell halves split horizontally, so the support face is the flattish side of the lower half
with rounded edges): barrel (motor + gearbox) along +x, chuck at +x, pistol grip with the battery along -y ending in a
flat battery foot. The upper housing is everything above the split plane z = 26 mm. The motor sits
in a cradle that forms part of the barrel's bottom (a 54 mm x 28 mm window): removing the motor
(stage 1 -> 2) opens a hole in the support face, so the candidate regions of stages 0-1 and 2-3
differ (paper Fig. rgo).

Shaver (Panasonic-like shaver lying on its back, elongated along +x): body with a rounded
rectangular section, raised head at +x. Stages remove the upper cover (above z = 20 mm), the battery
and the circuit board; the support face does not change.
"""
from __future__ import annotations

import argparse
import textwrap
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np
import trimesh

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"


# ----------------------------------------------------------------------------- primitives
def cylinder_x(radius: float, x0: float, x1: float, y: float, z: float, sections: int = 48) -> trimesh.Trimesh:
    a = 2 * np.pi * np.arange(sections) / sections
    ring = np.stack([np.full(sections, 0.0), y + radius * np.cos(a), z + radius * np.sin(a)], axis=1)
    pts = np.concatenate([ring + [x0, 0, 0], ring + [x1, 0, 0]])
    return trimesh.convex.convex_hull(pts)


def elliptic_cylinder_y(ax: float, az: float, x: float, z: float, y0: float, y1: float,
                        sections: int = 48) -> trimesh.Trimesh:
    a = 2 * np.pi * np.arange(sections) / sections
    ring = np.stack([x + ax * np.cos(a), np.zeros(sections), z + az * np.sin(a)], axis=1)
    pts = np.concatenate([ring + [0, y0, 0], ring + [0, y1, 0]])
    return trimesh.convex.convex_hull(pts)


def rounded_box(lo: Sequence[float], hi: Sequence[float], r_bottom: float, r_top: float,
                axis: int = 0, arc: int = 10) -> trimesh.Trimesh:
    """Box extruded along ``axis`` whose section (the other two axes, the second being z) has
    rounded corners: radius ``r_bottom`` at the bottom edges and ``r_top`` at the top edges."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    u_ax = 1 if axis == 0 else 0  # the horizontal section axis
    ulo, uhi, zlo, zhi = lo[u_ax], hi[u_ax], lo[2], hi[2]
    prof = []
    for (cu, cz, r, a0) in ((uhi - r_bottom, zlo + r_bottom, r_bottom, -np.pi / 2),
                            (uhi - r_top, zhi - r_top, r_top, 0.0),
                            (ulo + r_top, zhi - r_top, r_top, np.pi / 2),
                            (ulo + r_bottom, zlo + r_bottom, r_bottom, np.pi)):
        for t in np.linspace(a0, a0 + np.pi / 2, arc):
            prof.append((cu + r * np.cos(t), cz + r * np.sin(t)))
    prof = np.array(prof)
    pts = []
    for e in (lo[axis], hi[axis]):
        p = np.zeros((len(prof), 3))
        p[:, axis] = e
        p[:, u_ax] = prof[:, 0]
        p[:, 2] = prof[:, 1]
        pts.append(p)
    return trimesh.convex.convex_hull(np.concatenate(pts))


def box(lo: Sequence[float], hi: Sequence[float]) -> trimesh.Trimesh:
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def union(meshes: List[trimesh.Trimesh]) -> trimesh.Trimesh:
    out = trimesh.boolean.union(meshes, engine="manifold")
    out.merge_vertices()
    return out


def top_height(mesh: trimesh.Trimesh, x: float, y: float) -> float:
    """Height [m] of the highest upward-facing triangle of ``mesh`` over the point (x, y): where the
    tool meets the product from above (screw heads, grip points)."""
    tri = np.asarray(mesh.vertices, dtype=float)[np.asarray(mesh.faces, dtype=np.int64)]  # (F, 3, 3)
    nz = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2]
    tri = tri[nz > 1e-15]
    lo = tri[:, :, :2].min(axis=1)
    hi = tri[:, :, :2].max(axis=1)
    near = ((lo[:, 0] - x) - 1e-9 <= 0) & ((hi[:, 0] - x) + 1e-9 >= 0) \
        & ((lo[:, 1] - y) - 1e-9 <= 0) & ((hi[:, 1] - y) + 1e-9 >= 0)
    tri = tri[near]
    a = tri[:, 0]
    e1 = tri[:, 1] - a
    e2 = tri[:, 2] - a
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    dx = x - a[:, 0]
    dy = y - a[:, 1]
    s = (dx * e2[:, 1] - dy * e2[:, 0]) / det
    t = (e1[:, 0] * dy - e1[:, 1] * dx) / det
    eps = 1e-9
    inside = (s >= -eps) & (t >= -eps) & (s + t <= 1 + eps)
    z = (a[:, 2] + s * e1[:, 2] + t * e2[:, 2])[inside]
    if len(z) == 0:
        raise RuntimeError(f"no top surface above ({x}, {y})")
    return float(z.max())


class Component:
    def __init__(self, name: str, mass: float, mesh: trimesh.Trimesh = None, cog=None, visible: bool = True):
        self.name = name
        self.mass = mass
        self.mesh = mesh
        self.cog = np.asarray(cog, float) if cog is not None else np.asarray(mesh.center_mass, float)
        self.visible = visible and mesh is not None


def stage_mass_cog(parts: List[Component]) -> Tuple[float, np.ndarray]:
    m = sum(p.mass for p in parts)
    c = sum(p.mass * p.cog for p in parts) / m
    return m, c


# ----------------------------------------------------------------------------- products
def screwdriver() -> Dict:
    z_split = 0.026
    barrel = rounded_box([0.0, -0.026, 0.0], [0.165, 0.026, 0.048], 0.011, 0.018, axis=0)
    nose = cylinder_x(0.012, 0.160, 0.200, 0.0, 0.024, sections=32)
    grip = rounded_box([0.002, -0.132, 0.003], [0.046, -0.004, 0.039], 0.009, 0.012, axis=1)
    foot = rounded_box([-0.004, -0.160, 0.002], [0.052, -0.126, 0.040], 0.004, 0.006, axis=1, arc=6)
    shell = union([barrel, nose, grip, foot])
    below = box([-0.1, -0.3, -0.1], [0.4, 0.1, z_split])
    above = box([-0.1, -0.3, z_split], [0.4, 0.1, 0.2])
    window = box([0.068, -0.014, -0.01], [0.122, 0.014, z_split])
    lower_solid = trimesh.boolean.intersection([shell, below], engine="manifold")
    upper = trimesh.boolean.intersection([shell, above], engine="manifold")
    cradle = trimesh.boolean.intersection([lower_solid, window], engine="manifold")
    lower = trimesh.boolean.difference([lower_solid, window], engine="manifold")
    motor_can = cylinder_x(0.016, 0.064, 0.126, 0.0, 0.024, sections=32)
    motor_vis = union([motor_can, cradle])
    board_mesh = box([0.010, -0.076, z_split], [0.038, -0.030, z_split + 0.003])

    comps = {
        "upper_housing": Component("upper housing", 0.085, upper),
        "lower_housing": Component("lower housing (with chuck, gearbox and battery pack)", 0.090, lower),
        "battery": Component("battery pack (inside the grip)", 0.150, None, cog=[0.024, -0.090, 0.018]),
        "chuck": Component("chuck and gearbox", 0.045, None, cog=[0.170, 0.0, 0.024]),
        "motor": Component("motor with its cradle", 0.170, motor_vis, cog=[0.095, 0.0, 0.022]),
        "board": Component("circuit board", 0.030, board_mesh),
    }
    order = [
        ("intact", ["upper_housing", "lower_housing", "battery", "chuck", "motor", "board"]),
        ("upper_housing_removed", ["lower_housing", "battery", "chuck", "motor", "board"]),
        ("motor_removed", ["lower_housing", "battery", "chuck", "board"]),
        ("circuit_board_removed", ["lower_housing", "battery", "chuck"]),
    ]
    stage_meshes = {}
    for name, keys in order:
        vis = [comps[k].mesh for k in keys if comps[k].visible]
        stage_meshes[name] = union(vis) if len(vis) > 1 else vis[0]

    intact = stage_meshes["intact"]
    screw_xy = [(0.012, 0.012), (0.060, -0.014), (0.140, 0.012), (0.140, -0.012),
                (0.024, -0.045), (0.024, -0.105), (0.024, -0.140)]
    screws = [(x, y, top_height(intact, x, y)) for x, y in screw_xy]
    ops = {0: [], 1: [], 2: [], 3: []}
    for i, p in enumerate(screws, 1):
        ops[0].append(dict(type="screw_removal", name=f"screw-{i} removal", point_m=p,
                           force_n=[0.0, 0.0, -18.0], torque_nm=0.0))
    for i, p in enumerate(screws, 1):
        ops[0].append(dict(type="screw_tightening", name=f"screw-{i} tightening", point_m=p,
                           force_n=[0.0, 0.0, -18.0], torque_nm=-0.5))
    ops[0].append(dict(type="component_removal", name="dis-1", component="upper housing",
                       grip_point_m=(0.080, 0.0, top_height(intact, 0.080, 0.0)),
                       force_n=[1.17, 1.71, 7.42], torque_nm=0.30))
    s1 = stage_meshes["upper_housing_removed"]
    ops[1].append(dict(type="component_removal", name="dis-2", component="motor",
                       grip_point_m=(0.095, 0.0, top_height(s1, 0.095, 0.0)),
                       force_n=[1.39, 3.34, 13.44], torque_nm=0.06))
    s2 = stage_meshes["motor_removed"]
    ops[2].append(dict(type="component_removal", name="dis-3", component="circuit board",
                       grip_point_m=(0.024, -0.053, top_height(s2, 0.024, -0.053)),
                       force_n=[3.47, 2.17, 3.13], torque_nm=0.31))
    stages = []
    for s, (name, keys) in enumerate(order):
        m, c = stage_mass_cog([comps[k] for k in keys])
        stages.append(dict(name=name, mesh=f"meshes/stage{s}_{name}.stl", mass_kg=m, cog_m=c, operations=ops[s],
                           components=[comps[k].name for k in keys]))
    return dict(
        name="screwdriver",
        surface=dict(friction=0.19, source=(
            "fitted, not measured: the twin's lateral slip (F ~ 238 N x mu on the planned layout) "
            "least-squares in log to the paper's |dF| of x-p, x-n, y-p, y-n (Table "
            "tab:directional_limits, geometric mean 44.99 N); BENCHMARKS.md 'Predicted directional limits'")),
        description="Panasonic-like cordless screwdriver, L-shaped, lying on its side; 7 housing screws along +z.",
        stages=stages, meshes=stage_meshes,
        notes=textwrap.dedent("""\
            Operations: the 7 screws are removed (18 N along -z at the screw head, no torque) and
            tightened (0.5 N*m about z, modelled as -0.5 N*m for a right-hand thread seen from
            above, with the same 18 N press force) on the intact product (stage 0); dis-1 (upper
            housing), dis-2 (motor) and dis-3 (circuit board) are pulled on the stage that still
            holds the component (stages 0, 1, 2), with the peak force components of Table
            tab:operational_wrenches (unfavourable signs: +x, +y, +z = pulling up) and the peak
            |M_z| as the direct torque about z; the table's |M_x|, |M_y| are the force's lever to
            the sensor and are rebuilt by the evaluator from the grip point. Stage 3 carries no
            operation (gravity only)."""),
    )


def shaver() -> Dict:
    z_split = 0.020
    body = rounded_box([0.0, -0.026, 0.0], [0.122, 0.026, 0.034], 0.010, 0.008, axis=0)
    head = rounded_box([0.118, -0.029, 0.006], [0.160, 0.029, 0.046], 0.012, 0.010, axis=0)
    below = box([-0.1, -0.2, -0.1], [0.119, 0.2, z_split])
    above = box([-0.1, -0.2, z_split], [0.119, 0.2, 0.2])
    lower_body = trimesh.boolean.intersection([body, below], engine="manifold")
    upper_cover = trimesh.boolean.intersection([body, above], engine="manifold")
    head_part = union([head, trimesh.boolean.intersection([body, box([0.119, -0.2, -0.1], [0.3, 0.2, 0.2])],
                                                          engine="manifold")])
    battery = cylinder_x(0.0085, 0.012, 0.064, 0.0, 0.0125, sections=32)
    board_mesh = box([0.070, -0.018, z_split - 0.002], [0.110, 0.018, z_split + 0.001])
    comps = {
        "upper_cover": Component("upper cover", 0.030, upper_cover),
        "lower_body": Component("lower body", 0.045, lower_body),
        "head": Component("head with motor and blades", 0.060, head_part, cog=[0.140, 0.0, 0.026]),
        "battery": Component("battery", 0.032, battery),
        "board": Component("circuit board", 0.012, board_mesh),
    }
    order = [
        ("intact", ["upper_cover", "lower_body", "head", "battery", "board"]),
        ("upper_cover_removed", ["lower_body", "head", "battery", "board"]),
        ("battery_removed", ["lower_body", "head", "board"]),
        ("circuit_board_removed", ["lower_body", "head"]),
    ]
    stage_meshes = {}
    for name, keys in order:
        stage_meshes[name] = union([comps[k].mesh for k in keys if comps[k].visible])
    ops = {0: [], 1: [], 2: [], 3: []}
    ops[0].append(dict(type="component_removal", name="dis-1", component="upper cover",
                       grip_point_m=(0.060, 0.0, top_height(stage_meshes["intact"], 0.060, 0.0)),
                       force_n=[3.34, 3.76, 9.11], torque_nm=0.31))
    ops[1].append(dict(type="component_removal", name="dis-2", component="battery",
                       grip_point_m=(0.038, 0.0, top_height(stage_meshes["upper_cover_removed"], 0.038, 0.0)),
                       force_n=[1.81, 1.72, 12.44], torque_nm=0.15))
    ops[2].append(dict(type="component_removal", name="dis-3", component="circuit board",
                       grip_point_m=(0.090, 0.0, top_height(stage_meshes["battery_removed"], 0.090, 0.0)),
                       force_n=[2.49, 1.67, 7.60], torque_nm=0.16))
    stages = []
    for s, (name, keys) in enumerate(order):
        m, c = stage_mass_cog([comps[k] for k in keys])
        stages.append(dict(name=name, mesh=f"meshes/stage{s}_{name}.stl", mass_kg=m, cog_m=c, operations=ops[s],
                           components=[comps[k].name for k in keys]))
    return dict(
        name="shaver",
        surface=dict(friction=0.76, grip_twist_torque_nm=2.6, source=(
            "fitted, not measured: friction = the twin's lateral slip (F ~ 90 N x mu on the planned "
            "layout) least-squares in log to the paper's |dF| of x-p, x-n, y-p, y-n (geometric mean "
            "68.15 N); grip twist = the twin's a-p/a-n (|dM| ~ 0.67 x the grip's twist torque) to the "
            "paper's 1.51/2.01 N*m, whose small |dF| (7.82/11.45 N) says the hands did not slip "
            "(Table tab:directional_limits); BENCHMARKS.md 'Predicted directional limits'")),
        description="Panasonic-like electric shaver, elongated, lying on its back; head at +x.",
        stages=stages, meshes=stage_meshes,
        notes=textwrap.dedent("""\
            Operations: dis-1 (upper cover), dis-2 (battery) and dis-3 (circuit board) are pulled on
            the stage that still holds the component (stages 0, 1, 2) with the peak force components
            of Table tab:operational_wrenches (unfavourable signs: +x, +y, +z = pulling up) and the
            peak |M_z| as the direct torque about z. The shaver has no screw operation. Stage 3 is
            gravity only."""),
    )


# ----------------------------------------------------------------------------- writing
def _fmt(v) -> str:
    return "[" + ", ".join(f"{round(float(x), 6) + 0.0:.6g}" for x in v) + "]"


def render_yaml(prod: Dict) -> str:
    L = []
    L.append(f"# Product '{prod['name']}': generated by cell_description.products.generate_meshes")
    L.append("# (do not edit by hand; edit the generator and rerun it). Format: see the package README,")
    L.append("# section 'Product folders'. All values SI: metres, kilograms, newtons, newton-metres; object")
    L.append("# frame with z up, screw axes along +z, the product resting on the hands from below.")
    for line in prod["notes"].splitlines():
        L.append("# " + line)
    L.append("format_version: 1")
    L.append(f"name: {prod['name']}")
    L.append(f"description: \"{prod['description']}\"")
    L.append("units: SI")
    L.append("# models: left out = every model of the hand catalogue (cell_description/data/hands.yaml,")
    L.append("# paper Table tab:sgb_models), in catalogue order")
    L.append("evaluator: {}                # per-product overrides of config/planner.yaml (same nesting)")
    surf = prod.get("surface")
    if surf:
        L.append("surface:                     # ASSUMED contact parameters of this product (see `source`)")
        L.append(f"  friction: {surf['friction']:g}               # pad <-> product Coulomb friction (planner slip, twin pads)")
        if surf.get("grip_twist_torque_nm") is not None:
            L.append(f"  grip_twist_torque_nm: {surf['grip_twist_torque_nm']:g}    # the gripper's fingers turn on the product beyond this")
        L.append(f"  source: \"{surf['source']}\"")
    L.append("stages:")
    for st in prod["stages"]:
        L.append(f"  - name: {st['name']}")
        L.append(f"    # components present: {', '.join(st['components'])}")
        L.append(f"    mesh: {st['mesh']}")
        L.append(f"    mass_kg: {st['mass_kg']:.6g}")
        L.append(f"    cog_m: {_fmt(st['cog_m'])}")
        if not st["operations"]:
            L.append("    operations: []             # gravity only")
            continue
        L.append("    operations:")
        for op in st["operations"]:
            L.append(f"      - type: {op['type']}")
            L.append(f"        name: \"{op['name']}\"")
            if op["type"] == "component_removal":
                L.append(f"        component: \"{op['component']}\"")
                L.append(f"        grip_point_m: {_fmt(op['grip_point_m'])}")
            else:
                L.append(f"        point_m: {_fmt(op['point_m'])}")
            L.append(f"        force_n: {_fmt(op['force_n'])}")
            L.append(f"        torque_nm: {op['torque_nm']:.6g}")
    return "\n".join(L) + "\n"


def write_product(prod: Dict, out_dir: Path) -> None:
    folder = out_dir / prod["name"]
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    for st in prod["stages"]:
        mesh = prod["meshes"][st["name"]]
        mesh.export(folder / st["mesh"], file_type="stl")
    (folder / "product.yaml").write_text(render_yaml(prod))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=BUILTIN_DIR, help="output folder (default: the built-in products)")
    args = ap.parse_args(argv)
    for make in (screwdriver, shaver):
        prod = make()
        write_product(prod, args.out)
        for st in prod["stages"]:
            p = args.out / prod["name"] / st["mesh"]
            print(f"{prod['name']:12s} {st['name']:24s} {p.stat().st_size / 1024:6.1f} kB  "
                  f"mass {st['mass_kg']:.3f} kg  CoG {_fmt(st['cog_m'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
