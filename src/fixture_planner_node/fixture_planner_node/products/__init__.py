"""The planner's view of a product: :mod:`cell_description.products` plus its ``evaluator:`` block.

The product format, its loader, the built-in products and the hand catalogue are the cell's
description (package ``cell_description``); this module adds what only the planner knows: a
product's ``evaluator:`` overrides must form a valid planner configuration with the packaged
defaults, checked when the planner loads the product (they are merged into the configuration by
:func:`fixture_planner_node.config.load_config` with ``product=``). Errors are the planner's
:class:`~fixture_planner_node.errors.ProductError`, which is also a
:class:`cell_description.errors.ProductError`.

Example:
    >>> from fixture_planner_node.products import load_product
    >>> p = load_product("screwdriver")
    >>> p.models.names
    ('SGB10', 'SGB20', 'SGB30', 'SGB40')
"""
from __future__ import annotations

from pathlib import Path
from typing import Union

from cell_description import products as description
from cell_description.errors import ProductError as DescriptionProductError
from cell_description.products import (BUILTIN_DIR, PRODUCT_FILES, ModelTable, Operation, Product, Stage,
                                       builtin_products)

from ..config import config_from_dict, load_config_dict, merge_overrides
from ..errors import ConfigError, ProductError

__all__ = ["BUILTIN_DIR", "PRODUCT_FILES", "ModelTable", "Operation", "Product", "Stage", "builtin_products",
           "load_product", "resolve_product_file"]


def resolve_product_file(name_or_path: Union[str, Path]) -> Path:
    """The product file for a built-in name, a product folder, or a product file path."""
    try:
        return description.resolve_product_file(name_or_path)
    except DescriptionProductError as exc:
        raise ProductError(str(exc)) from None


def load_product(product: Union[str, Path, Product]) -> Product:
    """Load and validate a product for the planner.

    Args:
        product: a built-in product name, a product folder or file (see
            :func:`cell_description.products.load_product`), or a product already loaded by it.

    Returns:
        The :class:`~cell_description.products.Product`, its ``evaluator:`` overrides checked
        against the packaged planner configuration.

    Raises:
        ProductError: the description's message (file, field, value), or the override that does not
            form a valid configuration.
    """
    if isinstance(product, Product):
        loaded = product
    else:
        try:
            loaded = description.load_product(product)
        except DescriptionProductError as exc:
            raise ProductError(str(exc)) from None
    try:  # the evaluator overrides must form a valid configuration with the packaged defaults
        config_from_dict(merge_overrides(load_config_dict(), loaded.evaluator_overrides),
                         source=f"{loaded.source}: evaluator")
    except ConfigError as exc:
        raise ProductError(str(exc)) from None
    return loaded
