"""``design --regional`` and ``margin --regional`` (aw.cli.regional), in process."""

from __future__ import annotations

import json

import pytest

from aw.cli.commands import main

UNSTABLE = {"plant": {"A": [[1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]},
            "controller": {"A": [[0.0]], "B": [[1.0]], "C": [[2.0]], "D": [[3.0]]},
            "saturation": {"lower": [-1.0], "upper": [1.0]}}


@pytest.fixture
def system(tmp_path):
    path = tmp_path / "SYSTEM.json"
    path.write_text(json.dumps(UNSTABLE))
    return path


def test_regional_design_and_margin(system, tmp_path, capsys):
    out = tmp_path / "DESIGN.json"
    assert main(["design", str(system), "--regional", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    record = json.loads(out.read_text())
    region = record["region"]
    assert record["verified"] and summary["verified"] and not summary["capped"]
    # ẋ = x + u with |u| ≤ 1 cannot come back from |x| ≥ 1 (tests/test_regional.py)
    assert 0.95 <= region["beta"] <= 1.0 + 1e-6
    assert region["coordinates"] == "plant state, controller state"
    assert len(region["P"]) == 2 and len(record["L"]) == 1
    assert main(["margin", str(system), "--gain", str(out), "--regional"]) == 0
    again = json.loads(capsys.readouterr().out)["region"]
    assert again["beta"] == pytest.approx(region["beta"], rel=1e-4)


def test_the_global_design_points_to_the_regional_one(system, tmp_path, capsys):
    out = tmp_path / "DESIGN.json"
    assert main(["design", str(system), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--regional" in err[0] and not out.exists()


@pytest.mark.parametrize("extra, needle", [
    (["--regional", "--robust"], "does not combine with --robust"),
    (["--objective", "axes"], "--objective needs --regional"),
    (["--regional", "--objective", "directions"], "needs directions"),
])
def test_bad_regional_options_exit_2(system, tmp_path, capsys, extra, needle):
    out = tmp_path / "DESIGN.json"
    assert main(["design", str(system), *extra, "--out", str(out)]) == 2
    assert needle in capsys.readouterr().err and not out.exists()


def test_directions_of_the_wrong_size_exit_2(system, tmp_path, capsys):
    points = tmp_path / "POINTS.json"
    points.write_text(json.dumps([[1.0, 0.0, 0.0]]))
    out = tmp_path / "DESIGN.json"
    assert main(["design", str(system), "--regional", "--objective", "directions",
                 "--directions", str(points), "--out", str(out)]) == 2
    assert "directions must be" in capsys.readouterr().err and not out.exists()


def test_energy_gives_the_regional_l2_bound(system, tmp_path, capsys):
    """--energy: the regional L2 bound of aw.core.regional.regional_performance, in the
    design and for a given L; for a small energy it is the linear loop's gain (0.5 here)."""
    from aw.core.regional import regional_performance
    from aw.io.files import read_system

    out = tmp_path / "DESIGN.json"
    assert main(["design", str(system), "--regional", "--energy", "0.3", "--out",
                 str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    record = json.loads(out.read_text())
    perf = record["performance"]
    assert record["verified"] and summary["verified"] and record["method"] == "regional L2"
    ref = regional_performance(read_system(str(system), stable_plant=False), energy=0.3,
                               design=True)
    assert perf["gain"] == pytest.approx(ref.gain, rel=1e-6) and perf["energy"] == 0.3
    assert main(["margin", str(system), "--gain", str(out), "--regional", "--energy",
                 "1e-6"]) == 0
    small = json.loads(capsys.readouterr().out)["performance"]
    assert small["verified"] and small["gain"] == pytest.approx(0.5, rel=2e-3)


@pytest.mark.parametrize("extra, needle", [
    (["--regional", "--energy", "0"], "--energy must be a positive"),
    (["--energy", "0.1"], "--energy needs --regional"),
    (["--regional", "--energy", "0.1", "--objective", "axes"], "does not combine"),
])
def test_bad_energy_exits_2(system, tmp_path, capsys, extra, needle):
    out = tmp_path / "DESIGN.json"
    assert main(["design", str(system), *extra, "--out", str(out)]) == 2
    assert needle in capsys.readouterr().err and not out.exists()
