"""MuJoCo physics twin of the fixture cell (plain Python, no rclpy).

The product at its current stage lies on compliant suction balloon hands; a force/torque sensor sits
under the fixture; a kinematic tool pushes, grasps and pulls. Loss of support is what the simulation
shows. See README.md for the API, the model and the calibration.

The names below are imported on first use (MuJoCo and trimesh take a second or more to load), so
that ``cell_twin.entry_points`` can install the stop handlers before anything heavy is imported.
"""
import importlib

_EXPORTS = {
    ".errors": ("CellTwinError", "TwinModelError", "TwinSpecError", "TwinStateError"),
    ".spec": ("CellGeometry", "HandSpec", "RemovableComponent", "SgbModel", "StageSpec", "SupportThresholds",
              "TwinConfig", "hands_from_layout", "load_mesh"),
    ".model_builder": ("snap_to_surface",),
    ".twin": ("CellTwin", "SupportState", "TwinEvent"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = [
    "CellGeometry", "CellTwin", "CellTwinError", "HandSpec", "RemovableComponent", "SgbModel", "StageSpec",
    "SupportState", "SupportThresholds", "TwinConfig", "TwinEvent", "TwinModelError", "TwinSpecError",
    "TwinStateError", "hands_from_layout", "load_mesh", "snap_to_surface",
]


def __getattr__(name):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'cell_twin' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
