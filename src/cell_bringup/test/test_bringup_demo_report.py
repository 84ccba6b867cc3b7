"""The demo's report is written whatever the run measured: a trial kind that failed every time
leaves "n/a" cells, not a crash after the bag was recorded."""
from types import SimpleNamespace

import yaml

from cell_analysis import paper_peaks_path, report_from_peaks
from cell_bringup.demo import write_report

LAYOUT = {"hands": [{"id": i, "model": "SGB30", "position": [0.01 * i, 0.0, 0.0]} for i in (1, 2, 3)],
          "stages": [{"index": 0, "name": "intact", "quality": 0.9, "feasible": True}],
          "C": 1.0, "Q": 0.9, "J": 0.95}


def _report(tmp_path, keep_directions):
    data = yaml.safe_load(paper_peaks_path().read_text())
    screwdriver = data["objects"]["screwdriver"]
    del screwdriver["operations"]["dis-1"]                     # every dis-1 trial failed
    screwdriver["directions"] = {d: v for d, v in screwdriver["directions"].items() if d in keep_directions}
    path = tmp_path / "peaks.yaml"
    path.write_text(yaml.safe_dump(data))
    return report_from_peaks(path)


def test_report_with_no_directional_data_has_na_cells(tmp_path):
    report = _report(tmp_path, keep_directions=())
    assert report.to_dict()["objects"]["screwdriver"]["mean"] is None
    path = write_report(tmp_path, "screwdriver", LAYOUT, [SimpleNamespace(trials_done=9, trials_failed=9)],
                        [], report, tmp_path / "bag", [])
    text = path.read_text()
    assert "Object mean margin: twin n/a %, paper 66.9 %" in text
    assert "| 0 (intact) | 0.900 | True | 9 | 9 |" in text


def test_report_with_partial_data_shows_what_was_measured(tmp_path):
    report = _report(tmp_path, keep_directions=("x-p", "a-p"))
    text = write_report(tmp_path, "screwdriver", LAYOUT, [], [], report, tmp_path / "bag", []).read_text()
    row = next(line for line in text.splitlines() if line.startswith("| x-p |"))
    assert row.count("37.20") == 2                               # twin (from the peaks) and paper
    assert "| direction | model limit |" in text
    assert "| dis-1 |" not in text.split("## Full tables")[0]        # not measured: no margin row


def test_predicted_limits_of_the_planned_layout_are_in_the_report_columns():
    import json
    from pathlib import Path

    from cell_bringup.demo import predicted_limits

    root = Path(__file__).resolve().parents[2] / "fixture_planner_node" / "examples"
    layout = json.loads((root / "screwdriver_layout.json").read_text())
    pred = predicted_limits("screwdriver", layout)
    assert len(pred) == 11 and 20.0 < pred["x-p"] < 200.0 and 0.5 < pred["a-p"] < 20.0
    assert predicted_limits("no_such_product", layout) == {}
