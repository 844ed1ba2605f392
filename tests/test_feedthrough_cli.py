"""The command line with the feedthrough L̃: ``design --feedthrough`` writes ``"L_tilde"``
beside ``"L"``; ``margin`` and ``simulate`` accept such a DESIGN.json (absent ``L_tilde``
means zero); every new error path exits 2 with one line on stderr.

The main paths run as subprocesses (``sys.executable -m aw``), the error paths in-process
through ``aw.cli.commands``. SYSTEM.json is written by hand in the documented format.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from loops import random_parts

from aw.cli import main

REPO = Path(__file__).resolve().parents[1]


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aw", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, check=False)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ft_cli")
    plant, ctrl = random_parts(4)

    def ss(mats):
        return {k: np.asarray(v, dtype=float).tolist() for k, v in zip("ABCD", mats,
                                                                       strict=True)}
    system = {"plant": ss(plant), "controller": ss(ctrl),
              "saturation": {"lower": [-1.0, -0.5], "upper": [1.0, 2.0]}}
    (tmp / "sys.json").write_text(json.dumps(system))
    proc = run("design", "sys.json", "--feedthrough", "--out", "design.json", cwd=tmp)
    return tmp, proc


def test_design_feedthrough_writes_L_tilde(files):
    tmp, proc = files
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    rec = json.loads((tmp / "design.json").read_text())
    Lt = rec["L_tilde"]
    assert isinstance(Lt, list) and len(Lt) == 2 and all(len(r) == 2 for r in Lt)
    assert Lt[0][0] == 0.0 and Lt[1][1] == 0.0 and rec["structure"] == "offdiagonal"
    assert np.asarray(rec["L"]).shape == (2, 2)
    assert rec["verified"] and rec["well_posed"]
    assert json.loads(proc.stdout)["L_tilde"] == Lt


def test_margin_and_simulate_accept_the_design(files):
    tmp, _ = files
    m = run("margin", "sys.json", "--gain", "design.json", cwd=tmp)
    assert m.returncode == 0, m.stderr
    out = json.loads(m.stdout)
    rec = json.loads((tmp / "design.json").read_text())
    assert out["L_tilde"] == rec["L_tilde"]
    assert out["circle_certified"]
    assert out["sector_margin"] == pytest.approx(out["sector_margin_frequency"], rel=1e-4)
    s = run("simulate", "sys.json", "--gain", "design.json", "--step", "1.5,-1",
            "--duration", "10", cwd=tmp)
    assert s.returncode == 0, s.stderr
    assert len(json.loads(s.stdout)["iae"]) == 2


def _rewrite(tmp: Path, name: str, L_tilde) -> str:
    rec = json.loads((tmp / "design.json").read_text())
    if L_tilde is None:
        rec.pop("L_tilde")
    else:
        rec["L_tilde"] = L_tilde
    (tmp / name).write_text(json.dumps(rec))
    return str(tmp / name)


def test_absent_or_zero_L_tilde_is_the_ordinary_margin(files, capsys):
    tmp, _ = files
    outs = []
    for name, Lt in (("absent.json", None), ("zero.json", [[0.0, 0.0], [0.0, 0.0]])):
        path = _rewrite(tmp, name, Lt)
        assert main(["margin", str(tmp / "sys.json"), "--gain", path]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    for o in outs:  # solve times differ between two runs
        o.pop("certificates")
    assert "L_tilde" not in outs[0] and outs[0] == outs[1]


@pytest.mark.parametrize("L_tilde, cmd, match", [
    ([[0.0, 2.0], [2.0, 0.0]], "margin", "P-matrix"),
    ([[0.0, 2.0], [2.0, 0.0]], "simulate", "P-matrix"),
    ([[0.0, 1.0]], "margin", "L_tilde"),
    ([["a", 0.0], [0.0, 0.0]], "simulate", "L_tilde"),
    ([[0.0, 0.5], [0.2, 0.0]], "margin --relaxed", "L_tilde"),
])
def test_bad_L_tilde_exits_2(files, capsys, L_tilde, cmd, match):
    tmp, _ = files
    path = _rewrite(tmp, "bad.json", L_tilde)
    args = cmd.split() + [str(tmp / "sys.json"), "--gain", path]
    if cmd == "simulate":
        args += ["--step", "1,1", "--duration", "1"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("aw: bad input") and match in err and "\n" not in err


@pytest.mark.parametrize("extra, match", [
    (["--feedthrough", "--weight", "w.json"], "--weight"),
    (["--feedthrough", "--alpha", "1,0.1"], "--alpha"),
])
def test_design_feedthrough_option_errors(files, capsys, extra, match):
    tmp, _ = files
    (tmp / "w.json").write_text(json.dumps({"channels": [{"num": [1.0], "den": [1.0, 1.0]}] * 2}))
    out = tmp / "never.json"
    code = main(["design", str(tmp / "sys.json"), *extra, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and match in err and "\n" not in err
    assert not out.exists()


def test_design_feedthrough_bad_structure_exits_2(files, capsys):
    tmp, _ = files
    with pytest.raises(SystemExit) as exc:
        main(["design", str(tmp / "sys.json"), "--feedthrough", "upper", "--out",
              str(tmp / "x.json")])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and "--feedthrough" in err and "\n" not in err
    assert not (tmp / "x.json").exists()


def test_design_feedthrough_full_robust(files, capsys):
    tmp, _ = files
    out = tmp / "robust.json"
    code = main(["design", str(tmp / "sys.json"), "--feedthrough", "full", "--robust",
                 "--alpha", "1,0.1", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    rec = json.loads(out.read_text())
    assert rec["structure"] == "full" and rec["alpha"] == [1.0, 0.1]
    assert rec["gamma_certified_by_design"] > 0 and rec["verified"]
    # the design's own γ is certified again by the analysis with the gains fixed
    assert rec["gamma_margin"] >= rec["gamma_certified_by_design"] * (1 - 1e-4)
    assert np.asarray(rec["L_tilde"]).shape == (2, 2)
