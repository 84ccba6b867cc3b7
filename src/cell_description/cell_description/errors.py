"""Typed errors of the cell description: one root, :class:`CellDescriptionError`.

Every error raised for bad input (a product folder, the hand catalogue, a cell-geometry file, an
unknown directional test) names the file, the field and the offending value, so that a CLI or a
node can print it as one line without a traceback. Packages that load a description catch these
classes (the planner's own ``ProductError`` derives from :class:`ProductError`, so catching this
one catches both).
"""
from __future__ import annotations


class CellDescriptionError(Exception):
    """Root of every error the cell description raises on purpose."""


class ProductError(CellDescriptionError):
    """A product folder, its YAML file or one of its meshes is invalid."""


class HandCatalogueError(CellDescriptionError):
    """The balloon-hand catalogue is invalid, or names a model it does not hold."""


class GeometryError(CellDescriptionError, ValueError):
    """A cell-geometry file is invalid, or a frame it does not define was asked for."""


class VocabularyError(CellDescriptionError, ValueError):
    """A name that is not in the shared vocabulary (a directional test, an operation kind)."""


def format_validation_error(source: str, exc) -> str:
    """Turn a pydantic ``ValidationError`` into one readable message per problem.

    Args:
        source: what was validated (usually a file path).
        exc: the ``pydantic.ValidationError``.

    Returns:
        ``"<source>: <field.path>: <message> (got <value>)"`` lines joined by newlines.
    """
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err.get("loc", ())) or "<root>"
        msg = err.get("msg", "invalid")
        if "input" in err and err.get("type") != "missing" and err.get("loc"):
            value = repr(err["input"])
            if len(value) > 80:
                value = value[:77] + "..."
            lines.append(f"{source}: {loc}: {msg} (got {value})")
        else:
            lines.append(f"{source}: {loc}: {msg}")
    return "\n".join(lines)
