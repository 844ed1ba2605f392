"""``python -m aw study``: the JSON document, the time series, and bad input (exit 2, one
line, nothing written).

The success path runs in-process on the session's default study (the designs are computed
once for the whole test session); the expected structure is the command's documented one,
and the unconstrained run's zero saturation follows from its definition (no limit)."""

from __future__ import annotations

import json
import shutil

import pyarrow.parquet as pq
import pytest

import aw.study
from aw.bench.parameters import data_directory
from aw.cli import main

pytestmark = pytest.mark.xdist_group("study")

TRACES = ("unconstrained", "linear", "no_AW", "AW", "AW_QcRc", "AW_QcRc_DeltaAct")


@pytest.fixture
def shared_study(default_study, monkeypatch):
    monkeypatch.setattr(aw.study, "Study", lambda bench: default_study)
    return default_study


def test_json_and_traces_of_figure_7(shared_study, tmp_path, capsys):
    out = tmp_path / "fig7.parquet"
    assert main(["study", "--json", "--traces", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenario"] == "fig7" and doc["actuator"] is False
    assert tuple(doc["traces"]) == TRACES
    for name, tr in doc["traces"].items():
        assert set(tr["iae"]) == {"torque", "speed"}
        assert set(tr["saturation_s"]) == {"pedal", "dyno"}
        assert (tr["deviation"] is None) == (name == "unconstrained")
    for name in ("unconstrained", "linear"):  # no limit: nothing saturates
        assert doc["traces"][name]["saturation_s"] == {"pedal": 0.0, "dyno": 0.0}
    assert doc["windup"]["present"] is True
    ratio = doc["windup"]["no_AW_over_unconstrained"]
    iae = {k: doc["traces"][k]["iae"] for k in ("no_AW", "unconstrained")}
    assert ratio["torque"] == pytest.approx(iae["no_AW"]["torque"] / iae["unconstrained"]
                                            ["torque"], rel=1e-12)
    table = pq.read_table(out)
    assert {"t", "no_AW.torque", "no_AW.pedal_command", "linear.speed_ref"} <= set(
        table.column_names)
    assert table.num_rows == len(shared_study.simulate(None).t)


def test_unknown_scenario_is_bad_input(tmp_path, capsys):
    out = tmp_path / "never.parquet"
    assert main(["study", "--scenario", "nope", "--json", "--traces", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and not out.exists()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "unknown scenario 'nope'" in lines[0] and "fig7" in lines[0]


def test_a_bench_outside_its_ranges_is_bad_input(tmp_path, capsys):
    params = json.loads((data_directory() / "bench_parameters.json").read_text())
    params["mechanics"]["theta_E"]["value"] = 4.0      # ten times the plausible 0.1-0.4
    path = tmp_path / "bench.json"
    path.write_text(json.dumps(params))
    for name in ("torque_map.csv",):
        shutil.copyfile(str(data_directory() / name), tmp_path / name)
    out = tmp_path / "never.rrd"
    assert main(["study", "--bench", str(path), "--json", "--rrd", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and not out.exists()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "mechanics.theta_E" in lines[0] and "plausible range" in lines[0]
