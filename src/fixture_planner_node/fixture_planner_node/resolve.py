"""The planner's inputs resolved once, at the edge: names become objects here and nowhere else.

The CLI and the node turn what the user names (a built-in product or a product folder, a
configuration file, overrides) into a :class:`~fixture_planner_node.physics.Evaluator` whose
``config`` is the one validated :class:`~fixture_planner_node.config.PlannerConfig` (file, then the
product's ``evaluator:`` block, then overrides; ``config.search`` is the search configuration).
Everything below the edge (:func:`fixture_planner_node.search.plan`, the ablations, the evaluator)
takes these objects; nothing keeps a module-level cache.

* :func:`load_evaluator` builds one evaluator (the CLI, tests, benchmarks).
* :class:`EvaluatorCache` is an explicit cache owned by a long-lived caller (the node): one
  configuration file read once, one evaluator per product, rebuilt when the product's file or a
  mesh changes.

Example:
    >>> from fixture_planner_node.resolve import load_evaluator
    >>> from fixture_planner_node.search import plan
    >>> ev = load_evaluator("shaver", overrides={"search": {"bo": {"pool_size": 64}}})
    >>> res = plan(ev, seed=1, seeds=20, iterations=10, init="random")            # doctest: +SKIP
"""
from __future__ import annotations

import threading
from pathlib import Path
from typing import Any, Dict, Optional, Tuple, Union

from .config import ConfigLayer, PlannerConfig, build_config, file_layer, load_config, product_layer
from .physics.evaluator import Evaluator
from .products import Product, load_product, resolve_product_file

ProductRef = Union[str, Path, Product]


def load_evaluator(product: ProductRef, config_file: Union[None, str, Path] = None,
                   overrides: Optional[Dict[str, Any]] = None) -> Evaluator:
    """The evaluator of ``product`` under ``config_file`` (default: the packaged one) and ``overrides``.

    Args:
        product: a built-in product name, a product folder or file, or a loaded :class:`Product`.
        config_file: a complete configuration YAML (default ``$FIXTURE_PLANNER_CONFIG`` or the
            packaged ``config/planner.yaml``).
        overrides: nested overrides merged last (e.g. smaller ``search:`` budgets in tests).

    Raises:
        ProductError: the product does not exist or is invalid.
        ConfigError: the configuration is invalid (the message names file, key and value).
    """
    prod = product if isinstance(product, Product) else load_product(product)
    return Evaluator(prod, load_config(config_file, overrides, product=prod))


class EvaluatorCache:
    """Evaluators per product under one configuration, for a caller that plans many times (the node).

    The configuration file is read and validated once, at construction (:attr:`config`: without any
    product's block). :meth:`get` builds a product's evaluator the first time and returns the same
    object afterwards, unless the product file or one of its meshes changed since (then it is
    rebuilt). Thread-safe.

    Args:
        config_file: as for :func:`load_evaluator`.
        overrides: as for :func:`load_evaluator`.

    Raises:
        ConfigError: the configuration file is missing or invalid.
    """

    def __init__(self, config_file: Union[None, str, Path] = None, overrides: Optional[Dict[str, Any]] = None):
        self._layers = [file_layer(config_file)]
        if overrides:
            self._layers.append(ConfigLayer("overrides", overrides))
        self.config: PlannerConfig = build_config(self._layers)
        self._evaluators: Dict[str, Tuple[str, Evaluator]] = {}
        self._lock = threading.Lock()

    def get(self, product: ProductRef) -> Evaluator:
        """The evaluator of ``product`` (a name, folder, file or loaded :class:`Product`).

        Raises:
            ProductError, ConfigError: as for :func:`load_evaluator`.
        """
        if isinstance(product, Product):
            return self._build(product)
        key = str(resolve_product_file(product).resolve())
        with self._lock:
            hit = self._evaluators.get(key)
            if hit is not None:
                try:
                    if hit[1].product.identity() == hit[0]:
                        return hit[1]
                except OSError:  # a file went away: reload (and report it)
                    pass
            ev = self._build(load_product(key))
            self._evaluators[key] = (ev.product.identity(), ev)
            return ev

    def _build(self, prod: Product) -> Evaluator:
        base = self._layers[:1] + [product_layer(prod)] + self._layers[1:]
        return Evaluator(prod, build_config(base))
