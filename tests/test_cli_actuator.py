"""Tests of the command line's actuator and weight options (aw.cli):
``margin --actuator ACT.json``, ``margin --weight WEIGHT.json`` and
``design --robust --weight WEIGHT.json``.

Every malformed ACT.json/WEIGHT.json must give exit code 2, exactly one line on stderr,
no traceback and no file written. Files are written here by hand in the documented format
(``{"channels": [{"num": [...], "den": [...]}, ...]}``), not with aw.core.channels.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from aw.cli import main

REPO = Path(__file__).resolve().parents[1]

#: 2/((s+1)(s+2)) with a PI controller (the README's SISO loop of tests/test_cli.py).
SISO = {
    "plant": {"A": [[-1.0, 0.0], [1.0, -2.0]], "B": [[1.0], [0.0]], "C": [[0.0, 2.0]],
              "D": [[0.0]]},
    "controller": {"A": [[0.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.5]]},
    "saturation": {"lower": [-1.0], "upper": [1.0]},
}
#: a fast, well-damped actuator: 100/(s² + 8s + 100) (ω_n = 10, ζ = 0.4)
ACTUATOR = {"channels": [{"num": [100.0], "den": [1.0, 8.0, 100.0]}]}
#: a weight with W(0) = 0 that covers it: W(s) = s (2s + 20)/(s² + 14s + 100)
WEIGHT = {"channels": [{"num": [2.0, 20.0, 0.0], "den": [1.0, 14.0, 100.0]}]}

MALFORMED = {
    "malformed JSON": ('{"channels": [', "not valid JSON"),
    "not an object": ([1.0, 2.0], "must hold a JSON object"),
    "missing channels": ({"chanels": []}, "no \"channels\""),
    "wrong count": ({"channels": ACTUATOR["channels"] * 2}, "2 channel(s) but the loop has 1"),
    "improper": ({"channels": [{"num": [1.0, 0.0, 0.0], "den": [1.0, 1.0]}]}, "improper"),
    "unstable": ({"channels": [{"num": [1.0], "den": [1.0, -1.0]}]}, "unstable"),
    "non-numeric": ({"channels": [{"num": ["1"], "den": [1.0, 1.0]}]}, "non-numeric"),
    "zero denominator": ({"channels": [{"num": [1.0], "den": [0.0]}]}, "leading denominator"),
    "non-finite": ('{"channels": [{"num": [NaN], "den": [1, 1]}]}', "non-finite"),
    "channel not an object": ({"channels": [[1.0]]}, "must be an object"),
    "missing den": ({"channels": [{"num": [1.0]}]}, "lacks den"),
}


def write(path: Path, obj) -> Path:
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return path


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def files(tmp_path: Path) -> dict[str, Path]:
    return {"system": write(tmp_path / "system.json", SISO),
            "gain": write(tmp_path / "design.json", {"L": [[0.4]]}),
            "act": write(tmp_path / "act.json", ACTUATOR),
            "weight": write(tmp_path / "weight.json", WEIGHT)}


def assert_bad_input(rc: int, out: str, err: str, words: str) -> None:
    assert rc == 2
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("aw: bad input:") and "Traceback" not in err
    assert words in err, err


# ----------------------------------------------------------------------------- error paths


@pytest.mark.parametrize("case", sorted(MALFORMED))
@pytest.mark.parametrize("option", ["--actuator", "--weight"])
def test_margin_refuses_malformed_files(capsys, tmp_path: Path, files, case: str,
                                        option: str) -> None:
    obj, words = MALFORMED[case]
    bad = write(tmp_path / "bad.json", obj)
    rc, out, err = run(capsys, "margin", files["system"], "--gain", files["gain"], option, bad)
    assert_bad_input(rc, out, err, words)
    what = "actuator" if option == "--actuator" else "weight"
    assert f"{what} file" in err


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_design_refuses_malformed_weights_and_writes_nothing(capsys, tmp_path: Path, files,
                                                             case: str) -> None:
    obj, words = MALFORMED[case]
    bad = write(tmp_path / "bad.json", obj)
    out_file = tmp_path / "out.json"
    rc, out, err = run(capsys, "design", files["system"], "--robust", "--weight", bad,
                       "--out", out_file)
    assert_bad_input(rc, out, err, words)
    assert not out_file.exists()


def test_weight_needs_robust(capsys, tmp_path: Path, files) -> None:
    out_file = tmp_path / "out.json"
    rc, out, err = run(capsys, "design", files["system"], "--weight", files["weight"],
                       "--out", out_file)
    assert_bad_input(rc, out, err, "--weight needs --robust")
    assert not out_file.exists()


def test_missing_file(capsys, tmp_path: Path, files) -> None:
    rc, out, err = run(capsys, "margin", files["system"], "--gain", files["gain"],
                       "--actuator", tmp_path / "nope.json")
    assert_bad_input(rc, out, err, "cannot read actuator file")


def test_no_traceback_in_a_subprocess(tmp_path: Path, files) -> None:
    bad = write(tmp_path / "bad.json", MALFORMED["unstable"][0])
    proc = subprocess.run([sys.executable, "-m", "aw", "margin", str(files["system"]),
                           "--gain", str(files["gain"]), "--actuator", str(bad)],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "actuator file" in proc.stderr and "channel 1: unstable" in proc.stderr


# ----------------------------------------------------------------------------- success


def test_margin_with_actuator_and_weight(capsys, files) -> None:
    rc, out, err = run(capsys, "margin", files["system"], "--gain", files["gain"],
                       "--actuator", files["act"], "--weight", files["weight"])
    assert rc == 0, err
    data = json.loads(out)
    assert "gamma_margin" in data and "sector_margin" in data   # the usual analysis
    ka = data["known_actuator"]
    assert isinstance(ka["certified"], bool) and isinstance(ka["margin"], float)
    # a fast, damped actuator on a loop with a large circle margin: certified, and the
    # frequency-domain twin agrees (negative margin)
    assert ka["certified"] and ka["margin"] < 0.0
    assert data["weighted_k"] > 0.0 and data["weighted_k_verified"]
    assert data["weight"] == WEIGHT["channels"]
    assert 0.0 < data["weighted_cover_ratio"] < 1.0
    assert data["weighted_covers_actuator"] == (data["weighted_cover_ratio"]
                                                < data["weighted_k"])


def test_design_with_weight_records_it_and_margin_recovers_k(capsys, tmp_path: Path,
                                                             files) -> None:
    out_file = tmp_path / "weighted.json"
    rc, out, err = run(capsys, "design", files["system"], "--robust", "--weight",
                       files["weight"], "--out", out_file)
    assert rc == 0, err
    summary = json.loads(out)
    record = json.loads(out_file.read_text())
    assert record["weight"] == WEIGHT["channels"]
    assert record["k"] == record["gamma_certified_by_design"] == summary["k"] > 0.0
    # analysis with L fixed certifies at least what the design certified (same LMI)
    rc, out, err = run(capsys, "margin", files["system"], "--gain", out_file, "--weight",
                       files["weight"])
    assert rc == 0, err
    assert json.loads(out)["weighted_k"] >= record["k"] * (1.0 - 1e-3)
