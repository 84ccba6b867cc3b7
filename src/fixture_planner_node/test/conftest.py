"""Fixtures of the fixture_planner_node tests: synthetic product folders with flat plates, whose
physics can be derived by hand."""
import math
import pytest
import trimesh
import yaml


def plate_mesh(half_x=0.10, half_y=0.10, thick=0.01, hole=None):
    """A flat plate, bottom at z = 0, centred on the origin; ``hole`` = (x0, x1, y0, y1) cut through."""
    m = trimesh.creation.box(extents=[2 * half_x, 2 * half_y, thick],
                             transform=trimesh.transformations.translation_matrix([0, 0, thick / 2]))
    if hole is not None:
        x0, x1, y0, y1 = hole
        cut = trimesh.creation.box(extents=[x1 - x0, y1 - y0, 3 * thick],
                                   transform=trimesh.transformations.translation_matrix([(x0 + x1) / 2, (y0 + y1) / 2, thick / 2]))
        m = trimesh.boolean.difference([m, cut], engine="manifold")
    return m


def triangle(side, center=(0.0, 0.0), z=0.0, snap=0.001):
    """Vertices of a (nearly) equilateral triangle of the given side around ``center`` [m], snapped to
    the 1 mm surface grid so that the stage mapping leaves them unchanged (x, y); with the default
    centre its centroid stays exactly at the origin (vertices (58, 0), (-29, +-50) mm)."""
    r = side / math.sqrt(3.0)
    pts = [[center[0] + r * math.cos(a), center[1] + r * math.sin(a), z] for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]
    if snap:
        pts = [[round(p[0] / snap) * snap, round(p[1] / snap) * snap, p[2]] for p in pts]
    return pts


def edge_margin(point, verts, radius):
    """Tipping margin of ``point`` inside a triangle of equal circles (radius) by hand: the smallest
    distance to the triangle's edge lines plus the radius (valid while the nearest boundary piece is
    a tangent segment, i.e. the point lies inside the triangle)."""
    import numpy as np

    p = np.asarray(point, float)[:2]
    v = np.asarray(verts, float)[:, :2]
    d = []
    for i in range(3):
        a, b = v[i], v[(i + 1) % 3]
        t = b - a
        d.append(abs(t[0] * (p[1] - a[1]) - t[1] * (p[0] - a[0])) / np.hypot(*t))
    return min(d) + radius


@pytest.fixture
def make_product(tmp_path):
    """Factory: ``make_product(stages, evaluator=None, models=None, name="plate", surface=None)`` writes a product
    folder and returns its path. Each stage dict may hold ``mesh`` (a trimesh), ``mass_kg``,
    ``cog_m``, ``operations``; defaults: a 0.2 m plate, 1 kg, CoG at the origin, no operation."""
    counter = {"n": 0}

    def make(stages, evaluator=None, models=None, name="plate", surface=None):
        counter["n"] += 1
        folder = tmp_path / f"{name}{counter['n']}"
        (folder / "meshes").mkdir(parents=True)
        st_out = []
        for i, st in enumerate(stages):
            mesh = st.get("mesh") or plate_mesh()
            rel = f"meshes/stage{i}.stl"
            mesh.export(folder / rel)
            st_out.append({"name": st.get("name", f"stage{i}"), "mesh": rel, "mass_kg": st.get("mass_kg", 1.0),
                           "cog_m": list(st.get("cog_m", [0.0, 0.0, 0.005])), "operations": st.get("operations", [])})
        data = {"format_version": 1, "name": name, "units": "SI",
                "evaluator": evaluator if evaluator is not None else {"physics": {"cog_uncertainty_offsets_m": []}},
                "stages": st_out}
        if models is not None:
            data["models"] = models
        if surface is not None:
            data["surface"] = surface
        (folder / "product.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
        return folder

    return make


@pytest.fixture
def shapes():
    """The geometry helpers of this conftest (test modules cannot import it under importlib mode)."""
    from types import SimpleNamespace

    return SimpleNamespace(plate_mesh=plate_mesh, triangle=triangle, edge_margin=edge_margin)


# ---------------------------------------------------------------------- search (planner search tests)
#: nested overrides of the ``search:`` section that make a whole plan take about a second (method
#: paper unless a test names another; the evolve section sized for a few-second evolve plan)
TINY_SEARCH = {
    "method": "paper",
    "evolve": {"evaluations": 8000, "batch": 1024, "instances": 4, "popsize": 12, "stall_generations": 15,
               "polish_parents": 3},
    "ddpm": {"random_samples": 96, "samples_per_round": 48, "rounds": 2, "train_top": 64, "train_steps_first": 40,
             "train_steps_refine": 15, "diffusion_steps": 20, "beta_end": 0.4, "hidden": 32, "layers": 2, "batch_size": 64},
    "bo": {"pool_size": 96, "pool_refill": 24, "pool_refill_every": 5},
    "gp": {"fit_max_points": 48, "refit_every": 20, "max_fit_iterations": 20, "context_records": 20},
    "diagnosis": {"top_reports": 10},
}


@pytest.fixture
def tiny_search():
    """The search configuration for fast test plans (``plan(ev, search=tiny_search, ...)``): the packaged
    ``search:`` section with :data:`TINY_SEARCH` merged in."""
    from fixture_planner_node.config import load_config

    return load_config(overrides={"search": TINY_SEARCH}).search


@pytest.fixture
def tiny_search_overrides():
    """:data:`TINY_SEARCH` as a plain mapping (a plan-batch catalogue's ``search:`` overrides)."""
    import copy

    return copy.deepcopy(TINY_SEARCH)


@pytest.fixture(scope="session")
def evaluators():
    """Evaluators of the built-in products under the packaged configuration, built once per test
    session (an explicit cache: ``evaluators.get("shaver")``)."""
    from fixture_planner_node.resolve import EvaluatorCache

    return EvaluatorCache()


@pytest.fixture
def tiny_config(tmp_path):
    """A planner configuration file: the packaged one with :data:`TINY_SEARCH` merged in."""
    from fixture_planner_node.config import load_config_dict, merge_overrides

    data = load_config_dict()
    data["search"] = merge_overrides(data["search"], TINY_SEARCH)
    path = tmp_path / "tiny_planner.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def blocked_product(make_product):
    """A 0.2 m plate product whose stage 1 ('shifted') has its CoG 0.6 m away from the plate: no
    layout can be feasible there (tipping)."""
    return make_product([{"name": "intact"}, {"name": "shifted", "cog_m": [0.6, 0.0, 0.005]}, {"name": "last"}],
                        name="blocked")
