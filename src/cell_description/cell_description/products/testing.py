"""Product folders that tests write for themselves: not built-ins, and shaped like neither.

The built-ins are elongated bodies lying on their side. :func:`write_ring_product` is a ring (an annulus, 140 mm
across, 30 mm high) carrying a block on one side, in three stages:

0. ``intact``: ring + block; one screw on the ring's top face is removed (18 N along -z);
1. ``unscrewed``: the same body, 2 g lighter; the block is pulled off (a component removal);
2. ``block_removed``: the ring alone, gravity only.

:func:`write_tee_product` is a flat T-shaped handle with a knob, its mass at one end (three stages,
a tightening among them).

Example:
    >>> from cell_description.products.testing import write_ring_product
    >>> folder = write_ring_product(tmp_path / "ring")   # doctest: +SKIP
    >>> load_product(folder).n_stages                    # doctest: +SKIP
    3
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import yaml

#: ring radii and height [m]
RING_R_IN, RING_R_OUT, RING_H = 0.03, 0.07, 0.03
#: the block on the ring's +x side: bounds [m] (it sinks 5 mm into the ring)
BLOCK_LO, BLOCK_HI = (0.035, -0.015, 0.025), (0.065, 0.015, 0.045)
RING_MASS, BLOCK_MASS, SCREW_MASS = 0.25, 0.08, 0.002   # [kg]
SCREW_POINT = (-0.05, 0.0, RING_H)                      # on the ring's top face [m]


def _box(lo, hi):
    """An axis-aligned box mesh from its lower and upper corners [m]."""
    import trimesh

    lo, hi = np.array(lo), np.array(hi)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def _mass_and_cog(parts):
    """Total mass and CoG (rounded to the micrometre) of ``(mass, cog)`` parts."""
    m = sum(p[0] for p in parts)
    return m, [round(float(v), 6) for v in sum(p[0] * p[1] for p in parts) / m]


def _meshes():
    import trimesh

    ring = trimesh.creation.annulus(RING_R_IN, RING_R_OUT, RING_H, sections=64)
    ring.apply_translation((0, 0, RING_H / 2))
    body = trimesh.boolean.union([ring, _box(BLOCK_LO, BLOCK_HI)], engine="manifold")
    body.merge_vertices()
    return ring, body


def write_ring_product(folder: Path, name: str = "ring_with_block", mesh_format: str = "stl",
                       overrides: Optional[dict] = None) -> Path:
    """Write the ring product to ``folder`` (created) and return it.

    Args:
        folder: the product folder to write (``product.yaml`` + ``meshes/``).
        name: the product's ``name``.
        mesh_format: ``stl``, ``obj``, ``ply`` or ``step`` (written in millimetres by
            :func:`write_step`, as CAD exports do).
        overrides: top-level fields to replace in the written ``product.yaml`` (bad-input tests).
    """
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    ring, body = _meshes()
    body_file, ring_file = f"meshes/body.{mesh_format}", f"meshes/ring.{mesh_format}"
    for mesh, file in ((body, body_file), (ring, ring_file)):
        if mesh_format in ("step", "stp"):
            write_step(mesh.vertices, mesh.faces, folder / file, unit_m=0.001)
        else:
            mesh.export(folder / file)
    ring_cog = np.array([0.0, 0.0, RING_H / 2])
    block_cog = (np.array(BLOCK_LO) + np.array(BLOCK_HI)) / 2
    screw_cog = np.array(SCREW_POINT) - (0, 0, 0.005)
    m0, c0 = _mass_and_cog([(RING_MASS, ring_cog), (BLOCK_MASS, block_cog), (SCREW_MASS, screw_cog)])
    m1, c1 = _mass_and_cog([(RING_MASS, ring_cog), (BLOCK_MASS, block_cog)])
    grip = [round(float(block_cog[0]), 6), 0.0, BLOCK_HI[2]]
    data = {
        "format_version": 1, "name": name, "units": "SI",
        "description": "A ring with a block on one side (a test product, written by the test).",
        "stages": [
            {"name": "intact", "mesh": body_file, "mass_kg": round(m0, 6), "cog_m": c0,
             "operations": [{"type": "screw_removal", "name": "ring screw removal",
                             "point_m": list(SCREW_POINT), "force_n": [0, 0, -18], "torque_nm": 0}]},
            {"name": "unscrewed", "mesh": body_file, "mass_kg": round(m1, 6), "cog_m": c1,
             "operations": [{"type": "component_removal", "name": "block pull", "component": "block",
                             "grip_point_m": grip, "force_n": [2.0, 1.5, 8.0], "torque_nm": 0.1}]},
            {"name": "block_removed", "mesh": ring_file, "mass_kg": RING_MASS,
             "cog_m": [float(v) for v in ring_cog], "operations": []},
        ],
    }
    data.update(overrides or {})
    (folder / "product.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder


#: the tee handle: a stem along x, a crossbar at its +x end, a knob on the stem [m]
TEE_STEM_LO, TEE_STEM_HI = (-0.08, -0.015, 0.0), (0.06, 0.015, 0.025)
TEE_BAR_LO, TEE_BAR_HI = (0.06, -0.05, 0.0), (0.09, 0.05, 0.025)
TEE_KNOB_XY, TEE_KNOB_R, TEE_KNOB_H = (-0.05, 0.0), 0.012, 0.015
#: the crossbar's screws on its top face: the removed one, the tightened one [m]
TEE_SCREW_OUT, TEE_SCREW_IN = (0.075, 0.035, TEE_STEM_HI[2]), (0.075, -0.035, TEE_STEM_HI[2])
TEE_STEM_MASS, TEE_BAR_MASS, TEE_KNOB_MASS = 0.12, 0.09, 0.03   # [kg]


def _tee_meshes():
    import trimesh

    knob = trimesh.creation.cylinder(TEE_KNOB_R, TEE_KNOB_H + 0.002, sections=48)
    knob.apply_translation((*TEE_KNOB_XY, TEE_STEM_HI[2] + TEE_KNOB_H / 2 - 0.001))   # sinks 2 mm into the stem
    handle = trimesh.boolean.union([_box(TEE_STEM_LO, TEE_STEM_HI), _box(TEE_BAR_LO, TEE_BAR_HI)], engine="manifold")
    body = trimesh.boolean.union([handle, knob], engine="manifold")
    for m in (handle, body):
        m.merge_vertices()
    return handle, body


def write_tee_product(folder: Path, name: str = "tee_handle") -> Path:
    """Write a second product unlike the built-ins and the ring to ``folder`` and return it: a flat
    T-shaped handle (a 140 mm stem, a 100 mm crossbar at its +x end) with a knob on the stem, in three
    stages:

    0. ``intact``: two screws on the crossbar, one removed (18 N along -z), one tightened (0.3 N*m: three SGB20 just hold it);
    1. ``unscrewed``: the knob is pulled off, up and sideways (a component removal);
    2. ``knob_removed``: a screw on the stem is removed with a 0.3 N*m twist.

    The mass sits at the crossbar end, so the CoG is far from the middle of the stem.
    """
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    handle, body = _tee_meshes()
    for mesh, file in ((body, "meshes/body.stl"), (handle, "meshes/handle.stl")):
        mesh.export(folder / file)

    def centre(lo, hi):
        return (np.array(lo) + np.array(hi)) / 2

    knob_cog = np.array([*TEE_KNOB_XY, TEE_STEM_HI[2] + TEE_KNOB_H / 2])
    handle_parts = [(TEE_STEM_MASS, centre(TEE_STEM_LO, TEE_STEM_HI)), (TEE_BAR_MASS, centre(TEE_BAR_LO, TEE_BAR_HI))]
    screw = (SCREW_MASS, np.array(TEE_SCREW_OUT) - (0, 0, 0.005))
    m0, c0 = _mass_and_cog(handle_parts + [(TEE_KNOB_MASS, knob_cog), screw])
    m1, c1 = _mass_and_cog(handle_parts + [(TEE_KNOB_MASS, knob_cog)])
    m2, c2 = _mass_and_cog(handle_parts)
    m0, m1, m2 = (round(float(m), 6) for m in (m0, m1, m2))
    top = TEE_STEM_HI[2]
    data = {
        "format_version": 1, "name": name, "units": "SI",
        "description": "A T-shaped handle with a knob (a test product, written by the test).",
        "stages": [
            {"name": "intact", "mesh": "meshes/body.stl", "mass_kg": m0, "cog_m": c0,
             "operations": [{"type": "screw_removal", "name": "crossbar screw removal",
                             "point_m": list(TEE_SCREW_OUT), "force_n": [0, 0, -18], "torque_nm": 0},
                            {"type": "screw_tightening", "name": "crossbar screw tightening",
                             "point_m": list(TEE_SCREW_IN), "force_n": [0, 0, -18], "torque_nm": -0.3}]},
            {"name": "unscrewed", "mesh": "meshes/body.stl", "mass_kg": m1, "cog_m": c1,
             "operations": [{"type": "component_removal", "name": "knob pull", "component": "knob",
                             "grip_point_m": [*TEE_KNOB_XY, top + TEE_KNOB_H],
                             "force_n": [3.0, -2.0, 9.0], "torque_nm": 0.2}]},
            {"name": "knob_removed", "mesh": "meshes/handle.stl", "mass_kg": m2, "cog_m": c2,
             "operations": [{"type": "screw_removal", "name": "stem screw removal",
                             "point_m": [-0.02, 0.0, top], "force_n": [0, 0, -15], "torque_nm": 0.3}]},
        ],
    }
    (folder / "product.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder


def write_step(vertices, faces, path: Path, unit_m: float = 1.0, name: str = "part") -> Path:
    """Write a closed triangle mesh (vertices in metres) as a STEP AP214 faceted B-rep: each
    triangle a planar face bounded by a POLY_LOOP, coordinates in ``unit_m`` (0.001: millimetres).
    Enough for tests of the STEP path; real products come from CAD."""
    v = np.asarray(vertices, float) / unit_m
    units = {1.0: "SI_UNIT($,.METRE.)", 0.001: "SI_UNIT(.MILLI.,.METRE.)"}[unit_m]
    lines: list = []

    def e(text: str) -> int:
        lines.append(f"#{len(lines) + 1}={text};")
        return len(lines)

    def vec(kind: str, x) -> int:
        return e(f"{kind}('',(" + ",".join(f"{c:.12E}" for c in x) + "))")

    u_len = e(f"(LENGTH_UNIT()NAMED_UNIT(*){units})")
    u_ang = e("(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.))")
    u_sol = e("(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT())")
    unc = e(f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#{u_len},'distance_accuracy_value','')")
    ctx = e(f"(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{unc}))"
            f"GLOBAL_UNIT_ASSIGNED_CONTEXT((#{u_len},#{u_ang},#{u_sol}))REPRESENTATION_CONTEXT('',''))")
    pts = [vec("CARTESIAN_POINT", p) for p in v]
    ids = []
    for a, b, c in np.asarray(faces, int):
        n = np.cross(v[b] - v[a], v[c] - v[a])
        ref = v[b] - v[a]
        origin, z, x = vec("CARTESIAN_POINT", v[a]), vec("DIRECTION", n / np.linalg.norm(n)), \
            vec("DIRECTION", ref / np.linalg.norm(ref))
        ax = e("AXIS2_PLACEMENT_3D('',#%d,#%d,#%d)" % (origin, z, x))
        plane = e("PLANE('',#%d)" % ax)
        loop = e("POLY_LOOP('',(#%d,#%d,#%d))" % (pts[a], pts[b], pts[c]))
        bound = e("FACE_OUTER_BOUND('',#%d,.T.)" % loop)
        ids.append(e("FACE_SURFACE('',(#%d),#%d,.T.)" % (bound, plane)))
    shell = e("CLOSED_SHELL('',(%s))" % ",".join(f"#{i}" for i in ids))
    brep = e("FACETED_BREP('%s',#%d)" % (name, shell))
    o, z, x = vec("CARTESIAN_POINT", (0, 0, 0)), vec("DIRECTION", (0, 0, 1)), vec("DIRECTION", (1, 0, 0))
    ax0 = e("AXIS2_PLACEMENT_3D('',#%d,#%d,#%d)" % (o, z, x))
    rep = e("FACETED_BREP_SHAPE_REPRESENTATION('%s',(#%d,#%d),#%d)" % (name, ax0, brep, ctx))
    app = e("APPLICATION_CONTEXT('automotive_design')")
    e("APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#%d)" % app)
    pctx = e("PRODUCT_CONTEXT('',#%d,'mechanical')" % app)
    prod = e("PRODUCT('%s','%s','',(#%d))" % (name, name, pctx))
    pdf = e("PRODUCT_DEFINITION_FORMATION('','',#%d)" % prod)
    pdc = e("PRODUCT_DEFINITION_CONTEXT('part definition',#%d,'design')" % app)
    pd = e("PRODUCT_DEFINITION('design','',#%d,#%d)" % (pdf, pdc))
    pds = e("PRODUCT_DEFINITION_SHAPE('','',#%d)" % pd)
    e("SHAPE_DEFINITION_REPRESENTATION(#%d,#%d)" % (pds, rep))
    head = ("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('','',(''),(''),'','','');\n"
            "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n")
    Path(path).write_text(head + "\n".join(lines) + "\nENDSEC;\nEND-ISO-10303-21;\n")
    return Path(path)
