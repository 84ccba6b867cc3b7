"""Typed errors of the fixture planner: one root, :class:`FixturePlannerError`.

Every error raised for bad user input (a product folder, a layout file, a configuration) names the file,
the field and the offending value, so that the CLI can print it without a traceback. A product that
the planner cannot use raises :class:`ProductError`, which is also the cell description's
:class:`cell_description.errors.ProductError` (what the other packages catch).
"""
from cell_description.errors import ProductError as _DescriptionProductError
from cell_description.errors import format_validation_error  # noqa: F401 - re-exported for the planner's modules


class FixturePlannerError(Exception):
    """Root of every error the planner raises on purpose."""


class ConfigError(FixturePlannerError):
    """The planner configuration (``config/planner.yaml`` or an override) is invalid."""


class ProductError(FixturePlannerError, _DescriptionProductError):
    """A product folder, its YAML file or one of its meshes is invalid, or its ``evaluator:``
    overrides do not make a valid planner configuration."""


class LayoutError(FixturePlannerError):
    """A layout (JSON file or arrays) is invalid for the product it is evaluated on."""


class CatalogueError(FixturePlannerError):
    """A ``plan-batch`` catalogue (file, entry, scenario or setting) is invalid."""


#: The package-named alias of the root error (``<Pkg>Error`` convention).
FixturePlannerNodeError = FixturePlannerError
