"""Load a product folder (``product.yaml`` + stage meshes) or a built-in product by name.

The planner merges a product's ``evaluator:`` section over its own configuration (the planner
validates it there); everything else a product says is read and checked here, without the planner.

Example:
    >>> from cell_description.products import load_product
    >>> p = load_product("screwdriver")
    >>> [s.name for s in p.stages]
    ['intact', 'upper_housing_removed', 'motor_removed', 'circuit_board_removed']
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import yaml
from pydantic import ValidationError

from ..errors import ProductError, format_validation_error
from ..hands import hand_catalogue
from ..vocabulary import COMPONENT_REMOVAL
from .schema import ProductSpec

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
PRODUCT_FILES = ("product.yaml", "product.yml", "product.json")
#: CAD files read through trimesh + cascadio (OpenCASCADE; any length unit, converted to metres)
STEP_SUFFIXES = (".step", ".stp")


@dataclass(frozen=True)
class ModelTable:
    """The product's balloon-hand models; arrays indexed by model index (the order of the YAML)."""

    names: Tuple[str, ...]
    r_suc: np.ndarray  # (n_models,) suction coverage radius [m]
    r_phy: np.ndarray  # (n_models,) physical collision radius [m]
    f_suc: np.ndarray  # (n_models,) maximum suction force [N]
    t_suc: np.ndarray  # (n_models,) torsional resistance limit [N*m]
    #: (n_models,) pad friction mu_s (assumed; the row's ``mu_s`` or hands.DEFAULT_FRICTION)
    friction: Optional[np.ndarray] = None
    #: per model ``(axial, lateral, bending, torsional)`` stiffness or ``None`` (assumed; the row's,
    #: else the catalogue's model of that name: :attr:`cell_description.hands.HandModel.compliance`)
    compliance: Optional[Tuple[Optional[Tuple[float, float, float, float]], ...]] = None

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Model index of ``name`` (case-insensitive). Raises KeyError naming the known models."""
        for i, n in enumerate(self.names):
            if n.lower() == str(name).lower():
                return i
        raise KeyError(f"unknown balloon-hand model {name!r}; this product has {', '.join(self.names)}")


@dataclass(frozen=True)
class Operation:
    """One operation of a stage: ``kind`` is one of
    :data:`cell_description.vocabulary.PRODUCT_OPERATION_TYPES` (``screw_removal``,
    ``screw_tightening``, ``component_removal``); ``point`` the application (screw or grip)
    point [m], ``force`` the task force F_op [N] on the object, ``torque`` the direct torque T_op
    about +z [N*m]."""

    kind: str
    name: str
    point: np.ndarray
    force: np.ndarray
    torque: float
    component: str = ""


@dataclass
class Stage:
    """One disassembly stage: mesh (object frame, z up), mass M_s [kg], CoG C_s [m], operations."""

    index: int
    name: str
    mesh_path: Path
    mass: float
    cog: np.ndarray
    operations: Tuple[Operation, ...]
    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    #: the fields computed from the closed mesh instead of read (``("mass_kg", "cog_m")``, ...)
    computed: Tuple[str, ...] = ()


@dataclass
class Product:
    """A loaded, validated product. ``evaluator_overrides`` is the product's ``evaluator:`` section
    as written (the planner's business: it merges and validates it over its configuration)."""

    name: str
    description: str
    folder: Path
    source: Path
    models: ModelTable
    evaluator_overrides: Dict[str, Any]
    stages: List[Stage]
    spec: ProductSpec = field(repr=False)
    #: the ``surface:`` block's pad friction, or ``None`` (each model's catalogue ``mu_s``)
    surface_friction: Optional[float] = None
    #: the ``surface:`` block's grip twist torque [N*m], or ``None`` (the twin's default)
    grip_twist_torque_nm: Optional[float] = None
    #: where the ``surface:`` values come from ("" without the block)
    surface_source: str = ""

    @property
    def n_stages(self) -> int:
        return len(self.stages)

    def refers_to(self, name_or_path: Union[str, Path]) -> bool:
        """Whether ``name_or_path`` names this product: its ``name``, or a folder or product file
        that resolves to the file it was loaded from (so a user's folder works wherever a name does)."""
        ref = str(name_or_path).strip()
        if not ref:
            return False
        if ref == self.name:
            return True
        try:
            return resolve_product_file(ref).resolve() == self.source.resolve()
        except ProductError:
            return False

    def slug(self) -> str:
        """The product's name as a plain file or directory name (bag names, output folders):
        characters other than letters, digits, ``-`` and ``_`` become ``_``."""
        return re.sub(r"[^A-Za-z0-9_-]+", "_", self.name).strip("_") or "product"

    def identity(self) -> str:
        """A key that changes when the product file or one of its meshes changes (for caches)."""
        parts = [str(self.source), str(self.source.stat().st_mtime_ns)]
        for s in self.stages:
            parts += [str(s.mesh_path), str(s.mesh_path.stat().st_mtime_ns)]
        return "|".join(parts)


def builtin_products() -> List[str]:
    """Names of the built-in products (folders under ``cell_description/products/builtin``)."""
    return sorted(p.name for p in BUILTIN_DIR.iterdir() if p.is_dir() and any((p / f).is_file() for f in PRODUCT_FILES))


def resolve_product_file(name_or_path: Union[str, Path]) -> Path:
    """The product file for a built-in name, a product folder, or a product file path."""
    p = Path(name_or_path).expanduser()
    if p.is_file():
        return p
    if p.is_dir():
        found = [p / f for f in PRODUCT_FILES if (p / f).is_file()]
        if len(found) > 1:
            raise ProductError(f"{p}: product folder has {' and '.join(f.name for f in found)}: keep one "
                               "(which one is meant is ambiguous)")
        if found:
            return found[0]
        raise ProductError(f"{p}: product folder has no {' / '.join(PRODUCT_FILES)}")
    b = BUILTIN_DIR / str(name_or_path)
    if str(name_or_path) and "/" not in str(name_or_path) and b.is_dir():
        return resolve_product_file(b)
    raise ProductError(f"unknown product {str(name_or_path)!r}: not a product folder or file, and not a built-in "
                       f"product ({', '.join(builtin_products())})")


def _read_mapping(path: Path) -> Dict[str, Any]:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ProductError(f"{path}: cannot read product file ({exc})") from None
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except json.JSONDecodeError as exc:
        raise ProductError(f"{path}: not valid JSON: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ProductError(f"{path}: not valid YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise ProductError(f"{path}: the product file must be a mapping of fields, got {type(data).__name__}")
    return data


def _load_mesh(path: Path, where: str) -> Tuple[np.ndarray, np.ndarray]:
    import trimesh

    if not path.is_file():
        raise ProductError(f"{where}: mesh file not found: {path}")
    step = path.suffix.lower() in STEP_SUFFIXES
    if step:
        try:
            import cascadio  # noqa: F401 - trimesh's STEP reader
        except ImportError:
            raise ProductError(f"{where}: {path}: STEP meshes need the package cascadio (pinned in "
                               "requirements.txt; run `make setup`), or export the stage as STL/OBJ/PLY") from None
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
        if step:   # OpenCASCADE tessellates face by face: join the faces' shared vertices
            mesh.merge_vertices()
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types for bad files
        raise ProductError(f"{where}: cannot read mesh {path}: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ProductError(f"{where}: mesh {path} has no triangles")
    v = np.asarray(mesh.vertices, dtype=float)
    if not np.isfinite(v).all():
        raise ProductError(f"{where}: mesh {path} has non-finite vertex coordinates")
    ext = v.max(0) - v.min(0)
    if ext.max() > 5.0:
        raise ProductError(f"{where}: mesh {path} spans {ext.max():.3g} m; meshes must be in metres (SI)")
    return v, np.asarray(mesh.faces, dtype=np.int64)


def _mass_properties(st, v: np.ndarray, f: np.ndarray, where: str) -> Tuple[float, np.ndarray, Tuple[str, ...]]:
    """The stage's mass [kg] and CoG [m] as written, or computed from its closed mesh (uniform
    density) where the product asks for it: ``density_kg_m3`` instead of ``mass_kg``, no ``cog_m``."""
    computed = tuple(k for k, missing in (("mass_kg", st.mass_kg is None), ("cog_m", st.cog_m is None)) if missing)
    if not computed:
        return float(st.mass_kg), np.array(st.cog_m, float), ()
    import trimesh

    mesh = trimesh.Trimesh(v, f, process=True)
    asked = "density_kg_m3" if st.mass_kg is None else "cog_m"
    if not mesh.is_watertight or abs(mesh.volume) <= 0:
        raise ProductError(f"{where}.{asked}: {'left out' if asked == 'cog_m' else st.density_kg_m3}: computing "
                           f"{' and '.join(computed)} needs a closed (watertight) stage mesh; {st.mesh} is open")
    if mesh.volume < 0:
        mesh.invert()
    mass = float(st.mass_kg) if st.mass_kg is not None else float(st.density_kg_m3) * float(mesh.volume)
    cog = np.array(st.cog_m, float) if st.cog_m is not None else np.asarray(mesh.center_mass, float)
    return mass, cog, computed


def load_product(name_or_path: Union[str, Path]) -> Product:
    """Load and validate a product.

    Args:
        name_or_path: a built-in product name (``"screwdriver"``, ``"shaver"``), a product folder
            holding ``product.yaml``, or the product file itself.

    Returns:
        The :class:`Product`, meshes loaded.

    Raises:
        ProductError: with the file, the field (``stages.1.mass_kg``) and the offending value named
            (:class:`cell_description.errors.ProductError`; the ``evaluator:`` section is checked
            by the planner when it loads the product).
    """
    path = resolve_product_file(name_or_path).resolve()
    data = _read_mapping(path)
    try:
        spec = ProductSpec.model_validate(data)
    except ValidationError as exc:
        raise ProductError(format_validation_error(str(path), exc)) from None
    folder = path.parent
    m = spec.models
    surf = spec.surface
    # a product's surface friction is the pad <-> product friction of every model on it
    friction = np.array([x.friction if surf is None else surf.friction for x in m])
    # a product's own row that overrides a catalogue model without stiffnesses keeps the
    # catalogue's (an override of r_suc_m should not switch the cell's reading of the tests off)
    cat = hand_catalogue()
    compliance = tuple(x.compliance or cat.compliance(x.name) for x in m)
    models = ModelTable(tuple(x.name for x in m), np.array([x.r_suc_m for x in m]), np.array([x.r_phy_m for x in m]),
                        np.array([x.f_suc_n for x in m]), np.array([x.t_suc_nm for x in m]), friction, compliance)
    stages = []
    for i, st in enumerate(spec.stages):
        mesh_path = (folder / st.mesh).resolve()
        v, f = _load_mesh(mesh_path, f"{path}: stages.{i}.mesh")
        ops = []
        for op in st.operations:
            point = op.grip_point_m if op.type == COMPONENT_REMOVAL else op.point_m
            ops.append(Operation(op.type, op.name, np.array(point, float), np.array(op.force_n, float),
                                 float(op.torque_nm), getattr(op, "component", "")))
        mass, cog, computed = _mass_properties(st, v, f, f"{path}: stages.{i}")
        stages.append(Stage(i, st.name, mesh_path, mass, cog, tuple(ops), v, f, computed))
    return Product(spec.name, spec.description, folder, path, models, dict(spec.evaluator), stages, spec,
                   surface_friction=None if surf is None else float(surf.friction),
                   grip_twist_torque_nm=None if surf is None or surf.grip_twist_torque_nm is None
                   else float(surf.grip_twist_torque_nm),
                   surface_source="" if surf is None else surf.source)
