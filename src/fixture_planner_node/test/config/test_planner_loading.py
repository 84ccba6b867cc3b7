"""Planner configuration (config/loading.py): the packaged file, the layers merged once, their errors."""
import pytest
import yaml

from types import SimpleNamespace

from fixture_planner_node.config import (CONFIG_ENV, ConfigLayer, build_config, default_config_path, load_config,
                                         load_config_dict)
from fixture_planner_node.errors import ConfigError


def test_packaged_config_holds_the_paper_constants():
    cfg = load_config()
    assert default_config_path().name == "planner.yaml"
    assert cfg.surface.d_map_m == 0.001 and cfg.surface.cov_min == 0.90
    assert cfg.objective.default_weights == "J4"
    vw = cfg.objective.violation_weights
    assert (vw.geometry, vw.stability, vw.operation, vw.margin) == (1.0, 0.8, 0.8, 0.5)


def test_overrides_merge_and_validate():
    cfg = load_config(overrides={"physics": {"alpha_sf": 3.0}, "search": {"ddpm": {"rounds": 5}}})
    assert cfg.physics.alpha_sf == 3.0 and cfg.physics.g0_m_s2 == 9.81
    # the search section is typed; an override merges into the packaged one key by key
    assert cfg.search.ddpm.rounds == 5 and cfg.search.ddpm.hidden == 128 and cfg.search.bo.alpha_acq == 0.7
    # top-level sections the planner's schema does not type (the packaged repair section, read by
    # fixture_planner_node.repair) are kept raw, and an override adds its own
    packaged = set(load_config().extra_sections)
    assert set(load_config(overrides={"other": {"x": 1}}).extra_sections) == packaged | {"other"}
    assert load_config(overrides={"other": {"x": 1}}).extra_sections["other"] == {"x": 1}
    with pytest.raises(ConfigError, match=r"^overrides: physics.alpha_sf: .*\(got -2\)$"):
        load_config(overrides={"physics": {"alpha_sf": -2}})
    with pytest.raises(ConfigError, match=r"^overrides: search.rounds: Extra inputs are not permitted"):
        load_config(overrides={"search": {"rounds": 5}})
    with pytest.raises(ConfigError, match="gravity_direction"):
        load_config(overrides={"physics": {"gravity_direction": [0, 0, -2]}})
    with pytest.raises(ConfigError, match="J0"):
        load_config(overrides={"objective": {"default_weights": "J0"}})
    # the evolve method's shares: the longest screen and the expansion leave room for the cycles
    with pytest.raises(ConfigError, match=r"search.evolve: .*screen_max_fraction must be >= screen_fraction, got 0.05 < 0.08"):
        load_config(overrides={"search": {"evolve": {"screen_max_fraction": 0.05}}})
    with pytest.raises(ConfigError, match=r"screen_max_fraction \+ expand_fraction must be < 1 .*got 0.25 \+ 0.8"):
        load_config(overrides={"search": {"evolve": {"expand_fraction": 0.8}}})
    with pytest.raises(ConfigError, match=r"search.evolve.expand_best: .*\(got -1\)"):
        load_config(overrides={"search": {"evolve": {"expand_best": -1}}})


def test_config_file_errors(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("surface: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    data = load_config_dict()
    del data["quality"]["eta_q"]
    f = tmp_path / "planner.yaml"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"planner.yaml: quality.eta_q: Field required"):
        load_config(f)
    data["quality"]["eta_q"] = 4.0
    f.write_text(yaml.safe_dump(data))
    monkeypatch.setenv(CONFIG_ENV, str(f))
    assert load_config().quality.eta_q == 4.0


def test_layers_merge_in_order_and_errors_name_the_layer_that_set_the_key(tmp_path):
    """File, then the product's evaluator: block, then overrides; each error names its own source."""
    product = SimpleNamespace(source=tmp_path / "product.yaml",
                              evaluator_overrides={"physics": {"alpha_sf": 3.0, "tip_margin_min_m": 0.002}})
    cfg = load_config(product=product, overrides={"physics": {"alpha_sf": 4.0}})
    assert cfg.physics.alpha_sf == 4.0 and cfg.physics.tip_margin_min_m == 0.002
    assert cfg.layer_sources == (str(default_config_path()), str(product.source), "overrides")
    bad = SimpleNamespace(source=tmp_path / "product.yaml", evaluator_overrides={"physics": {"alpha_sf": -1}})
    with pytest.raises(ConfigError, match=rf"^{tmp_path}/product.yaml: evaluator.physics.alpha_sf: .*\(got -1\)$"):
        load_config(product=bad)
    # a later layer that sets the key takes the blame away (and the value) from the earlier one
    assert load_config(product=bad, overrides={"physics": {"alpha_sf": 2.0}}).physics.alpha_sf == 2.0
    # one problem per line, each from its own layer; a missing key is the file's
    data = load_config_dict()
    del data["quality"]["eta_q"]
    layers = [ConfigLayer("base.yaml", data), ConfigLayer("p.yaml", {"surface": {"cov_min": 2}}, "evaluator"),
              ConfigLayer("cli", {"search": {"bo": {"alpha_acq": -1}}})]
    with pytest.raises(ConfigError) as exc:
        build_config(layers)
    lines = sorted(str(exc.value).splitlines())
    assert lines == ["base.yaml: quality.eta_q: Field required",
                     "cli: search.bo.alpha_acq: Input should be greater than or equal to 0 (got -1)",
                     "p.yaml: evaluator.surface.cov_min: Input should be less than or equal to 1 (got 2)"]
    with pytest.raises(ConfigError, match="cli: the configuration must be a mapping"):
        build_config([ConfigLayer("base.yaml", load_config_dict()), ConfigLayer("cli", [1, 2])])


def test_the_file_is_read_on_every_load(tmp_path):
    """No module-level cache: a changed file is seen by the next load (same mtime or not)."""
    data = load_config_dict()
    f = tmp_path / "planner.yaml"
    f.write_text(yaml.safe_dump(data))
    assert load_config(f).physics.alpha_sf == data["physics"]["alpha_sf"]
    data["physics"]["alpha_sf"] = 7.5
    f.write_text(yaml.safe_dump(data))
    assert load_config(f).physics.alpha_sf == 7.5
