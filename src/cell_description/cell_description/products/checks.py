"""Plausibility checks of a loaded product: what the schema cannot see.

The loader checks that a product is well formed (types, signs, files); these checks ask whether it
is physically plausible. Each finding is named (``code``) and names the file, the field and the
value, so a user can find the line to fix:

=====================  =======  ==============================================================
code                   level    when
=====================  =======  ==============================================================
``density``            error    a closed stage mesh and its mass give a density outside
                                :data:`DENSITY_BOUNDS_KG_M3` (grams written as kilograms, or mm
                                as m)
``cog_outside``        error    the CoG lies farther than :data:`COG_TOLERANCE_M` outside the
                                convex hull of the stage mesh
``point_off_surface``  error    an operation's ``point_m`` / ``grip_point_m`` lies farther than
                                :data:`POINT_TOLERANCE_M` from the stage's surface
``mass_increase``      error    a stage is heavier than the stage before it (stages are removals)
``open_mesh``          warning  a stage mesh is not closed (watertight): no volume, no density
                                check, and the planner's bottom height map may have holes where
                                hands are then not mapped
=====================  =======  ==============================================================

Example:
    >>> from cell_description.products import load_product
    >>> from cell_description.products.checks import check_product
    >>> [f.code for f in check_product(load_product("shaver"))]
    []
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from .loader import Product, Stage

#: plausible mean density of a stage [kg/m^3] (foam ~50 ... tungsten ~19300)
DENSITY_BOUNDS_KG_M3 = (50.0, 20000.0)
#: how far a CoG may lie outside the stage's convex hull [m]
COG_TOLERANCE_M = 0.005
#: how far an operation or grip point may lie from the stage's surface [m]
POINT_TOLERANCE_M = 0.005

ERROR, WARNING = "error", "warning"


@dataclass(frozen=True)
class Finding:
    """One named result of a check: ``level`` is ``error`` or ``warning``; ``field`` the dotted
    path in the product file (``stages.1.mass_kg``), ``value`` the offending value as text."""

    level: str
    code: str
    file: str
    field: str
    value: str
    message: str

    def __str__(self) -> str:
        return f"{self.level}: {self.code}: {self.file}: {self.field} = {self.value}: {self.message}"


def _trimesh(stage: Stage):
    import trimesh

    return trimesh.Trimesh(stage.vertices, stage.faces, process=True)


@dataclass(frozen=True)
class StageGeometry:
    """What the checks measured on one stage mesh."""

    watertight: bool
    extents_m: np.ndarray         # (3,) bounding-box size [m]
    bounds_m: np.ndarray          # (2, 3) bounding box [m]
    volume_m3: Optional[float]    # None when the mesh is open
    density_kg_m3: Optional[float]
    boundary_edges: int


def stage_geometry(stage: Stage) -> StageGeometry:
    """Measure a stage mesh (closedness, extents, volume and the density its mass gives)."""
    m = _trimesh(stage)
    closed = bool(m.is_watertight)
    vol = float(abs(m.volume)) if closed else None
    dens = stage.mass / vol if vol else None
    edges = m.edges_sorted
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return StageGeometry(closed, m.extents.copy(), m.bounds.copy(), vol, dens, int((counts == 1).sum()))


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in np.asarray(v, float)) + "]"


def check_product(product: Product) -> List[Finding]:
    """All findings for ``product``, in stage order (an empty list: nothing implausible)."""
    src = str(product.source)
    out: List[Finding] = []
    prev = None
    for st in product.stages:
        f = f"stages.{st.index}"
        m = _trimesh(st)
        geo = stage_geometry(st)
        if not geo.watertight:
            out.append(Finding(WARNING, "open_mesh", src, f"{f}.mesh", str(st.mesh_path),
                               f"the mesh is not closed ({geo.boundary_edges} boundary edges): no volume or "
                               "density check, and where its bottom has holes no hand is mapped"))
        elif geo.density_kg_m3 is not None:
            lo, hi = DENSITY_BOUNDS_KG_M3
            if not lo <= geo.density_kg_m3 <= hi:
                out.append(Finding(ERROR, "density", src, f"{f}.mass_kg", f"{st.mass:g}",
                                   f"with the mesh's volume {geo.volume_m3 * 1e6:.4g} cm^3 that is "
                                   f"{geo.density_kg_m3:.4g} kg/m^3, outside [{lo:g}, {hi:g}] (mass in kg, "
                                   "mesh in metres?)"))
        d_cog = _outside_distance(m, st.cog)
        if d_cog > COG_TOLERANCE_M:
            out.append(Finding(ERROR, "cog_outside", src, f"{f}.cog_m", _fmt(st.cog),
                               f"{d_cog * 1000:.1f} mm outside the stage mesh's convex hull "
                               f"(allowed {COG_TOLERANCE_M * 1000:g} mm)"))
        for j, op in enumerate(st.operations):
            key = "grip_point_m" if op.kind == "component_removal" else "point_m"
            d = _surface_distance(m, op.point)
            if d > POINT_TOLERANCE_M:
                out.append(Finding(ERROR, "point_off_surface", src, f"{f}.operations.{j}.{key}", _fmt(op.point),
                                   f"{op.name!r} is {d * 1000:.1f} mm from the stage's surface "
                                   f"(allowed {POINT_TOLERANCE_M * 1000:g} mm)"))
        if prev is not None and st.mass > prev.mass + 1e-12:
            out.append(Finding(ERROR, "mass_increase", src, f"{f}.mass_kg", f"{st.mass:g}",
                               f"heavier than stage {prev.index} ({prev.mass:g} kg); each stage removes parts"))
        prev = st
    return out


def _segment_distance(p, a, b) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-30), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def _surface_distance(mesh, point) -> float:
    """Distance [m] from ``point`` to the nearest triangle of ``mesh`` (numpy, all triangles)."""
    p = np.asarray(point, float)[None]
    tri = np.asarray(mesh.triangles, float)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=1)
    ok = nn > 1e-30
    n_unit = np.where(ok[:, None], n / np.where(ok, nn, 1.0)[:, None], 0.0)
    d_plane = ((p - a) * n_unit).sum(1)
    q = p - d_plane[:, None] * n_unit                    # projection onto each triangle's plane
    inside = ok.copy()
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(v - u, q - u) * n).sum(1) >= -1e-18
    d = np.minimum.reduce([_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, c, a)])
    d = np.where(inside, np.abs(d_plane), d)
    return float(d.min())


def _outside_distance(hull, point) -> float:
    """0 inside the convex hull, else the distance [m] to its farthest-violated face plane (a
    lower bound of the distance to the hull)."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(np.asarray(hull.vertices, float)).equations     # n.x + d <= 0 inside
    return float(max(0.0, (eq[:, :3] @ np.asarray(point, float) + eq[:, 3]).max()))
