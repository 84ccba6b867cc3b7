"""The hand catalogue: the one written copy of the SGB models (paper Table tab:sgb_models)."""
import pytest

from cell_description.errors import HandCatalogueError
from cell_description.hands import CATALOGUE_FILE, hand_catalogue, load_hand_catalogue

# paper Table tab:sgb_models: suction radius, physical radius [mm], suction force [N], torsion [N*m]
PAPER = {"SGB10": (5.0, 15.0, 7.5, 0.06), "SGB20": (10.0, 21.5, 23.0, 0.11),
         "SGB30": (15.0, 33.0, 57.0, 0.17), "SGB40": (20.0, 37.5, 85.0, 0.23)}


def test_the_catalogue_is_the_papers_table_in_metres():
    cat = hand_catalogue()
    assert cat.names == tuple(PAPER)
    for name, (rs, rp, f, t) in PAPER.items():
        m = cat[name]
        assert (m.r_suc_m, m.r_phy_m, m.f_suc_n, m.t_suc_nm) == pytest.approx((rs / 1000, rp / 1000, f, t))
    assert load_hand_catalogue() == cat and hand_catalogue() is cat


def test_unknown_model_names_the_known_ones():
    with pytest.raises(HandCatalogueError, match="SGB50.*SGB10, SGB20, SGB30, SGB40"):
        hand_catalogue()["SGB50"]
    assert "SGB30" in hand_catalogue() and "SGB50" not in hand_catalogue()


@pytest.mark.parametrize("text, needles", [
    ("models:\n  - {name: A, r_suc_m: 0.02, r_phy_m: 0.01, f_suc_n: 1, t_suc_nm: 1}\n", ["models.0", "r_phy_m"]),
    ("models:\n  - {name: A, r_suc_m: 0.01, r_phy_m: 0.02, f_suc_n: -1, t_suc_nm: 1}\n", ["models.0.f_suc_n", "-1"]),
    ("models:\n  - {name: A, r_suc_m: 0.01, r_phy_m: 0.02, f_suc_n: 1, t_suc_nm: 1, colour: red}\n",
     ["models.0.colour"]),
    ("models:\n  - {name: A, r_suc_m: 0.01, r_phy_m: 0.02, f_suc_n: 1, t_suc_nm: 1}\n"
     "  - {name: A, r_suc_m: 0.01, r_phy_m: 0.02, f_suc_n: 1, t_suc_nm: 1}\n", ["'A' is used twice"]),
    ("models: [\n", ["not valid YAML"]),
])
def test_a_bad_catalogue_names_file_field_and_value(tmp_path, text, needles):
    path = tmp_path / "hands.yaml"
    path.write_text(text)
    with pytest.raises(HandCatalogueError) as ei:
        load_hand_catalogue(path)
    for n in [str(path), *needles]:
        assert n in str(ei.value), str(ei.value)


def test_the_packaged_file_is_where_the_docs_say():
    assert CATALOGUE_FILE.parts[-2:] == ("data", "hands.yaml") and CATALOGUE_FILE.is_file()
