"""Names resolved at the edge (resolve.py): load_evaluator and the node's explicit EvaluatorCache."""
import os

import pytest
import yaml

from fixture_planner_node.config import load_config_dict
from fixture_planner_node.errors import ConfigError, ProductError
from fixture_planner_node.resolve import EvaluatorCache, load_evaluator


def test_load_evaluator_merges_file_product_and_overrides(make_product, tmp_path):
    folder = make_product([{}], evaluator={"physics": {"alpha_sf": 3.0, "cog_uncertainty_offsets_m": []}})
    data = load_config_dict()
    data["physics"]["tip_margin_min_m"] = 0.004
    f = tmp_path / "planner.yaml"
    f.write_text(yaml.safe_dump(data))
    ev = load_evaluator(folder, f, overrides={"search": {"seeds": 7}})
    assert ev.config.physics.alpha_sf == 3.0                 # the product's block over the file
    assert ev.config.physics.tip_margin_min_m == 0.004        # the file
    assert ev.config.search.seeds == 7                        # the overrides
    assert ev.config.layer_sources == (str(f), str(ev.product.source), "overrides")


def test_cache_returns_one_evaluator_per_product_and_rebuilds_when_the_product_changes(make_product):
    cache = EvaluatorCache()
    folder = make_product([{}])
    ev = cache.get(folder)
    assert cache.get(folder) is ev and cache.get(folder / "product.yaml") is ev
    assert cache.get("shaver") is cache.get("shaver") and cache.get("shaver") is not ev
    st = os.stat(folder / "product.yaml")
    os.utime(folder / "product.yaml", ns=(st.st_atime_ns, st.st_mtime_ns + 10_000_000))
    again = cache.get(folder)
    assert again is not ev and again.config == ev.config
    with pytest.raises(ProductError, match="unknown product 'nope'"):
        cache.get("nope")


def test_cache_reads_its_configuration_file_once(tmp_path):
    data = load_config_dict()
    f = tmp_path / "planner.yaml"
    f.write_text(yaml.safe_dump(data))
    cache = EvaluatorCache(f)
    assert cache.config.physics.alpha_sf == data["physics"]["alpha_sf"]
    data["physics"]["alpha_sf"] = 9.0
    f.write_text(yaml.safe_dump(data))                        # a later edit does not reach the running node
    assert cache.get("shaver").config.physics.alpha_sf != 9.0
    assert EvaluatorCache(f).config.physics.alpha_sf == 9.0
    del data["quality"]
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=rf"^{f}: quality: Field required"):
        EvaluatorCache(f)
