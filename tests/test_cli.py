"""Tests of the command line ``python -m aw design|margin`` (aw.cli).

Run in-process through ``aw.cli.commands`` (capsys) and as subprocesses (no traceback on
stderr). Exit codes: 0 success, 1 infeasible LMIs, 2 bad input; an error is exactly one
line on stderr. SYSTEM.json files are written here by hand in the documented format
(aw.io docstring), not with aw.io.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from loops import random_parts

from aw.cli import main

REPO = Path(__file__).resolve().parents[1]



def system_obj(plant, ctrl, lower, upper) -> dict:
    def ss(mats):
        return {k: np.asarray(v, dtype=float).tolist() for k, v in zip("ABCD", mats,
                                                                       strict=True)}
    return {"plant": ss(plant), "controller": ss(ctrl),
            "saturation": {"lower": list(map(float, lower)), "upper": list(map(float, upper))}}


def random_system_obj() -> dict:
    plant, ctrl = random_parts(4)
    return system_obj(plant, ctrl, [-1.0, -0.5], [1.0, 2.0])


def siso_system_obj() -> dict:
    """2/((s+1)(s+2)) with a PI controller: small and fast for SCS."""
    plant = ([[-1.0, 0.0], [1.0, -2.0]], [[1.0], [0.0]], [[0.0, 2.0]], [[0.0]])
    ctrl = ([[0.0]], [[1.0]], [[1.0]], [[0.5]])
    return system_obj(plant, ctrl, [-1.0], [1.0])


def infeasible_system_obj() -> dict:
    """Plant 1/(s+1)³, static gain 7 plus a decoupled controller state that L drives but
    that never reaches uc: G = 7P/(1+7P) is independent of L and Re G > 1 near ω = 1.6
    (min Re 7P(jω) ≈ −1.75 < −1), so (14) is infeasible for every L; the loop is stable
    (the gain margin of P is 8)."""
    Ap = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -3.0, -3.0]]
    plant = (Ap, [[0.0], [0.0], [1.0]], [[1.0, 0.0, 0.0]], [[0.0]])
    ctrl = ([[-1.0]], [[0.0]], [[0.0]], [[7.0]])
    return system_obj(plant, ctrl, [-1.0], [1.0])


def write(path: Path, obj) -> Path:
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return path


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def h2_norm(obj: dict, L: np.ndarray, Qc=None, Rc=None) -> float:
    """‖Qc [0 I] (sI − A)⁻¹ (−[Bp; L]) Rc‖₂ from the SYSTEM object (book appendix, sections
    app-signs and app-h2)."""
    Ap, Bp, Cp = (np.array(obj["plant"][k]) for k in "ABC")
    Ac, Bc, Cc, Dc = (np.array(obj["controller"][k]) for k in "ABCD")
    A = np.block([[Ap - Bp @ Dc @ Cp, Bp @ Cc], [-Bc @ Cp, Ac]])
    nc, m = Ac.shape[0], Bp.shape[1]
    Qc = np.eye(nc) if Qc is None else np.diag(Qc)
    Rc = np.eye(m) if Rc is None else np.diag(Rc)
    B = -np.vstack([Bp, L]) @ Rc
    Cz = Qc @ np.hstack([np.zeros((nc, Ap.shape[0])), np.eye(nc)])
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    return float(np.sqrt(np.trace(Cz @ Wc @ Cz.T)))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """SYSTEM.json and a nominal DESIGN.json of the random loop (designed once)."""
    d = tmp_path_factory.mktemp("cli")
    system = write(d / "SYSTEM.json", random_system_obj())
    design = d / "DESIGN.json"
    assert main(["design", str(system), "--out", str(design)]) == 0
    return system, design


def one_line(err: str) -> None:
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("aw: ") and "Traceback" not in err


# ----------------------------------------------------------------------------- design


def test_design_writes_design_json(files, capsys, tmp_path):
    system, _ = files
    out_path = tmp_path / "D.json"
    rc, out, err = run(capsys, "design", system, "--out", out_path)
    assert rc == 0 and err == ""
    rec = json.loads(out_path.read_text())
    L = rec["L"]
    assert isinstance(L, list) and len(L) == 2 and all(isinstance(r, list) and len(r) == 2
                                                       for r in L)
    assert rec["verified"] is True
    assert rec["method"] == "nominal (14)"
    obj = random_system_obj()
    assert rec["h2_bound"] >= h2_norm(obj, np.array(L))
    assert rec["h2_bound"] <= h2_norm(obj, np.array(L)) * (1 + 1e-3)
    assert rec["gamma_margin"] > 0 and np.isfinite(rec["gamma_margin"])
    # stdout summarises the file
    summary = json.loads(out)
    assert summary == {k: rec[k] for k in ("h2_bound", "gamma_margin", "verified")}


def test_design_weights_change_result(files, capsys, tmp_path):
    system, design = files
    base = json.loads(design.read_text())
    obj = random_system_obj()
    # Qc on one controller state: a different L (and its H2 bound is the weighted norm)
    assert run(capsys, "design", system, "--qc", "1,5", "--out", tmp_path / "q.json")[0] == 0
    q = json.loads((tmp_path / "q.json").read_text())
    dL = np.abs(np.array(q["L"]) - np.array(base["L"])).max()
    assert dL > 1e-3 * np.abs(np.array(base["L"])).max()
    assert q["Qc_diag"] == [1.0, 5.0]
    assert q["h2_bound"] >= h2_norm(obj, np.array(q["L"]), Qc=[1.0, 5.0])
    # one value for all channels: Rc = 3 I scales T and the bound by 3
    assert run(capsys, "design", system, "--rc", "3", "--out", tmp_path / "r.json")[0] == 0
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["Rc_diag"] == [3.0, 3.0]
    assert r["h2_bound"] == pytest.approx(3 * base["h2_bound"], rel=1e-4)
    # Rc on one input channel raises the bound
    assert run(capsys, "design", system, "--rc", "1,10", "--out", tmp_path / "r2.json")[0] == 0
    r2 = json.loads((tmp_path / "r2.json").read_text())
    assert r2["h2_bound"] > 2 * base["h2_bound"]
    assert r2["h2_bound"] >= h2_norm(obj, np.array(r2["L"]), Rc=[1.0, 10.0])


def test_design_robust_alpha(files, capsys, tmp_path):
    system, design = files
    base = json.loads(design.read_text())
    out_path = tmp_path / "rob.json"
    rc, _, err = run(capsys, "design", system, "--robust", "--alpha", "1,0.1", "--out",
                     out_path)
    assert rc == 0 and err == ""
    rec = json.loads(out_path.read_text())
    assert rec["method"] == "robust (22)" and rec["alpha"] == [1.0, 0.1]
    assert rec["verified"] is True
    g = rec["gamma_certified_by_design"]
    assert 0 < g <= rec["gamma_margin"] * (1 + 1e-4)
    # robust LMI contains the circle LMI: its H2 bound cannot beat the nominal optimum
    assert rec["h2_bound"] >= base["h2_bound"] * (1 - 1e-6)


def test_design_scs(capsys, tmp_path):
    system = write(tmp_path / "siso.json", siso_system_obj())
    assert run(capsys, "design", system, "--out", tmp_path / "c.json")[0] == 0
    rc, _, err = run(capsys, "design", system, "--solver", "scs", "--out", tmp_path / "s.json")
    assert rc == 0 and err == ""
    c = json.loads((tmp_path / "c.json").read_text())
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["solver"] == "scs" and s["certificate"]["solver"] == "scs"
    assert s["verified"] is True
    assert s["h2_bound"] == pytest.approx(c["h2_bound"], rel=1e-2)
    assert s["h2_bound"] >= h2_norm(siso_system_obj(), np.array(s["L"]))


# ----------------------------------------------------------------------------- margin


def test_margin_matches_design(files, capsys):
    system, design = files
    rec = json.loads(design.read_text())
    rc, out, err = run(capsys, "margin", system, "--gain", design)
    assert rc == 0 and err == ""
    res = json.loads(out)
    assert res["gamma_margin"] == pytest.approx(rec["gamma_margin"], rel=1e-6)
    assert res["h2_bound"] == pytest.approx(rec["h2_bound"], rel=1e-3)
    np.testing.assert_allclose(res["L"], rec["L"])
    assert res["verified"] is True


def test_margin_relaxed(files, capsys):
    system, design = files
    rc, out, _ = run(capsys, "margin", system, "--gain", design, "--relaxed")
    assert rc == 0
    res = json.loads(out)
    assert res["gamma_margin_relaxed"] >= res["gamma_margin"] * (1 - 1e-6)


def test_margin_output_is_strict_json_when_circle_margin_unbounded(capsys, tmp_path):
    """w1 → uc is G = −0.5/(s + 0.5): Re G < 0 at every ω, so λmax(G + G*) < 0 and
    κ* = 2/sup λmax = ∞. The LMI value is capped, the frequency value is inf."""
    obj = {"plant": {"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]},
           "controller": {"A": [[-1.0]], "B": [[0.0]], "C": [[0.0]], "D": [[-0.5]]},
           "saturation": {"lower": [-1.0], "upper": [1.0]}}
    system = write(tmp_path / "neg.json", obj)
    gain = write(tmp_path / "L.json", {"L": [[0.0]]})
    rc, out, _ = run(capsys, "margin", system, "--gain", gain)
    assert rc == 0

    def reject(name):
        raise ValueError(f"non-JSON constant {name}")

    json.loads(out, parse_constant=reject)


# ----------------------------------------------------------------------------- exit codes


def _bad_systems() -> dict[str, str | dict]:
    good = random_system_obj()
    text = json.dumps(good)
    first = json.dumps(good["plant"]["A"][0][0])
    assert text.count(first) == 1

    def edit(fn):
        obj = json.loads(json.dumps(good))
        fn(obj)
        return obj

    return {
        "malformed": '{"plant": {"A": [[-1.0]], ',
        "not_object": "[1, 2, 3]",
        "shape_B": edit(lambda o: o["plant"].__setitem__("B", [[1.0, 0.0]] * 4)),
        "ragged": edit(lambda o: o["plant"].__setitem__("A", [[-1.0, 0.0], [0.0]])),
        "ctrl_inputs": edit(lambda o: o["controller"].update(B=[[1.0, 0.0, 0.0]] * 2,
                                                            D=[[0.0, 0.0, 0.0]] * 2)),
        "unstable": edit(lambda o: o["plant"].__setitem__(
            "A", [[0.2, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -2.0]])),
        "not_stabilising": edit(lambda o: o["controller"].__setitem__(
            "C", (-np.array(o["controller"]["C"])).tolist())),
        "plant_D": edit(lambda o: o["plant"].__setitem__("D", [[0.5, 0.0], [0.0, 0.0]])),
        "sat_zero": edit(lambda o: o["saturation"].__setitem__("lower", [0.0, -1.0])),
        "string_entry": edit(lambda o: o["plant"]["A"][0].__setitem__(0, "x")),
        "missing_section": edit(lambda o: o.pop("saturation")),
        "missing_key": edit(lambda o: o["controller"].pop("D")),
        "unknown_key": edit(lambda o: o.__setitem__("extra", 1)),
        "nan": text.replace(first, "NaN", 1),
        "infinity": text.replace(first, "-Infinity", 1),
        "overflow": text.replace(first, "-1e999", 1),   # parses as -inf
    }


BAD = _bad_systems()


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_system_exit_2(name, capsys, tmp_path):
    system = write(tmp_path / "SYSTEM.json", BAD[name])
    rc, out, err = run(capsys, "design", system, "--out", tmp_path / "D.json")
    assert rc == 2, err
    one_line(err)
    assert "bad input" in err
    assert not (tmp_path / "D.json").exists()


def test_bad_system_messages(capsys, tmp_path):
    cases = {"nan": "NaN", "infinity": "Infinity", "unstable": "0.2", "missing_key": "D",
             "missing_section": "saturation", "malformed": "not valid JSON",
             "overflow": "non-finite", "not_stabilising": "closed loop"}
    for name, word in cases.items():
        system = write(tmp_path / f"{name}.json", BAD[name])
        rc, _, err = run(capsys, "design", system, "--out", tmp_path / "D.json")
        assert rc == 2 and word in err, (name, err)


def test_nan_in_saturation_rejected(capsys, tmp_path):
    text = json.dumps(random_system_obj()).replace('"upper": [1.0', '"upper": [NaN', 1)
    system = write(tmp_path / "s.json", text)
    rc, _, err = run(capsys, "design", system, "--out", tmp_path / "D.json")
    assert rc == 2
    one_line(err)


@pytest.mark.parametrize("argv", [
    ["design", "{missing}", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--qc", "1,2,3", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--rc", "1,2,3", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--qc", "1,abc", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--qc", "1,-1", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--rc", "nan", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--alpha", "1,1", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--robust", "--alpha", "1,2,3", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--robust", "--alpha", "-1,1", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--solver", "mosek", "--out", "{tmp}/D.json"],
    ["design", "{system}", "--frobnicate", "--out", "{tmp}/D.json"],
    ["design", "{system}"],
    ["design", "{system}", "--out", "{tmp}/no/such/dir/D.json"],
    ["margin", "{system}", "--gain", "{missing}"],
    ["margin", "{system}", "--gain", "{badgain}"],
    ["margin", "{system}", "--gain", "{nogain}"],
    ["margin", "{system}"],
    ["frobnicate"],
    [],
])
def test_bad_invocation_exit_2(argv, files, capsys, tmp_path):
    system, _ = files
    write(tmp_path / "badgain.json", {"L": [[1.0, 2.0, 3.0]]})
    write(tmp_path / "nogain.json", {"h2_bound": 1.0})
    subs = {"system": system, "tmp": tmp_path, "missing": tmp_path / "missing.json",
            "badgain": tmp_path / "badgain.json", "nogain": tmp_path / "nogain.json"}
    args = [a.format(**subs) for a in argv]
    try:
        rc = main(args)
    except SystemExit as exc:   # argparse errors exit through the parser
        rc = exc.code
    _, err = capsys.readouterr()
    assert rc == 2, err
    one_line(err)


def test_infeasible_system_exit_1(capsys, tmp_path):
    system = write(tmp_path / "inf.json", infeasible_system_obj())
    rc, out, err = run(capsys, "design", system, "--out", tmp_path / "D.json")
    assert rc == 1
    one_line(err)
    assert "infeasible" in err and "(14)" in err
    assert out == "" and not (tmp_path / "D.json").exists()
    rc, _, err = run(capsys, "design", system, "--robust", "--out", tmp_path / "D.json")
    assert rc == 1
    one_line(err)


# ----------------------------------------------------------------------------- subprocess


def subprocess_aw(*argv, cwd):
    return subprocess.run([sys.executable, "-m", "aw", *map(str, argv)], capture_output=True,
                          text=True, cwd=cwd, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})


def test_subprocess_success_and_errors(tmp_path):
    system = write(tmp_path / "SYSTEM.json", siso_system_obj())
    ok = subprocess_aw("design", system, "--out", tmp_path / "D.json", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "Traceback" not in ok.stderr
    assert json.loads(ok.stdout)["verified"] is True
    assert json.loads((tmp_path / "D.json").read_text())["verified"] is True

    bad = write(tmp_path / "bad.json", BAD["malformed"])
    res = subprocess_aw("design", bad, "--out", tmp_path / "E.json", cwd=tmp_path)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    one_line(res.stderr)

    inf = write(tmp_path / "inf.json", infeasible_system_obj())
    res = subprocess_aw("design", inf, "--out", tmp_path / "E.json", "--bogus", cwd=tmp_path)
    assert res.returncode == 2   # argparse error, through the one-line parser
    assert "Traceback" not in res.stderr
    one_line(res.stderr)
    res = subprocess_aw("design", inf, "--out", tmp_path / "E.json", cwd=tmp_path)
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    one_line(res.stderr)



def test_design_route(capsys, tmp_path):
    """``--route frequency`` takes the frequency route (certificate solver ``kyp``) to the
    SDP's bound within 1e-3 (two certified bounds of one infimum); ``--route`` with a
    compensator is refused."""
    system = write(tmp_path / "siso.json", siso_system_obj())
    assert run(capsys, "design", system, "--route", "sdp", "--out", tmp_path / "s.json")[0] == 0
    rc, _, err = run(capsys, "design", system, "--route", "frequency", "--out",
                     tmp_path / "f.json")
    assert rc == 0 and err == ""
    s = json.loads((tmp_path / "s.json").read_text())
    f = json.loads((tmp_path / "f.json").read_text())
    assert s["certificate"]["solver"] == "clarabel" and f["certificate"]["solver"] == "kyp"
    assert f["verified"] is True
    assert f["h2_bound"] == pytest.approx(s["h2_bound"], rel=1e-3)
    assert f["h2_bound"] >= h2_norm(siso_system_obj(), np.array(f["L"]))
    rc, _, err = run(capsys, "design", system, "--order", "full", "--route", "frequency",
                     "--out", tmp_path / "c.json")
    assert rc == 2 and "--route" in err and not (tmp_path / "c.json").exists()
