"""The bench study (aw.study) and ``python -m aw table1``: shapes, consistency, certificates.

These run the three bench designs once (one ``Study`` per module, ~20 s).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from aw.cli import main
from aw.cli.bench import format_table1
from aw.core.analysis import allowable_uncertainty
from aw.core.frequency import allowable_uncertainty_frequency
from aw.io import read_system, write_json
from aw.study import DESIGNS, PAPER_TABLE_I, WEIGHT_SPAN, Study

pytestmark = [pytest.mark.xdist_group("study"), pytest.mark.pins]


@pytest.fixture(scope="module")
def study(default_study) -> Study:
    return default_study


@pytest.fixture(scope="module")
def table(study):
    return study.table1()


def test_table1_uio_entry(table):
    """The "uio" entry: L_uio for the extended pair built from the printed system, and its
    observer poles are those of A_ext − L_uio C_ext."""
    u = table["uio"]
    plant = table["system"]["plant"]
    Ap, Bp, Cp = (np.array(plant[k]) for k in "ABC")
    n, m = Ap.shape[0], Bp.shape[1]
    A_ext = np.block([[Ap, Bp], [np.zeros((m, n)), np.zeros((m, m))]])
    C_ext = np.hstack([Cp, np.zeros((Cp.shape[0], m))])
    L_uio = np.array(u["L_uio"])
    assert L_uio.shape == (n + m, Cp.shape[0])
    poles = np.linalg.eigvals(A_ext - L_uio @ C_ext)
    printed = np.array([complex(re, im) for re, im in u["observer_poles"]])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(printed), rtol=1e-8,
                               atol=1e-8)
    assert np.all(poles.real < 0)
    assert isinstance(u["extended_loop_verified"], bool)
    assert 0 < u["iae_ratio_vs_measured"] < 10


def test_table1_shape(table, study):
    assert set(table) >= {"system", "rows", "actuator_uncertainty_hinf", "uio"}
    assert [r["design"] for r in table["rows"]] == list(DESIGNS)
    loop = study.loop
    for row in table["rows"]:
        L = np.array(row["L"])
        assert L.shape == (loop.n_controller, loop.m)
        assert row["paper_gamma"] == PAPER_TABLE_I[row["design"]]
        assert row["verified"] is True
    json.dumps(table, allow_nan=False)


def test_table1_system_is_the_loop_the_lmis_used(table, study, tmp_path):
    """Re-reading the printed SYSTEM and re-analysing the printed L gives the printed γ."""
    path = tmp_path / "bench.json"
    write_json(path, table["system"])
    loop = read_system(path)
    np.testing.assert_allclose(loop.A, study.loop.A, rtol=0, atol=0)
    row = table["rows"][2]
    g = allowable_uncertainty(loop, np.array(row["L"])).value
    assert abs(g - row["gamma_margin"]) <= 1e-6 * max(g, 1e-12)


def test_table1_gamma_agrees_with_frequency_twin(table, study):
    loop = study.loop
    for row in table["rows"]:
        f = allowable_uncertainty_frequency(loop.lure(np.array(row["L"]))).value
        if f == 0.0:
            assert row["gamma_margin"] == 0.0
        else:
            assert abs(row["gamma_margin"] - f) < 1e-3 * f


def test_actuator_uncertainty_norm_matches_closed_form(table):
    # book appendix, app-bench-assumptions: ‖Δ_act − I‖∞ ≈ 1.655 for ζ = 0.4 (any ωn)
    assert abs(table["actuator_uncertainty_hinf"] - 1.655) < 5e-4
    zeta = 0.4
    w = np.logspace(-2, 2, 200_001)  # in units of ωn
    h = 1.0 / (1.0 - w**2 + 2j * zeta * w) - 1.0
    assert abs(np.abs(h).max() - table["actuator_uncertainty_hinf"]) < 1e-6


def test_robust_design_is_most_robust(table):
    gam = {r["design"]: r["gamma_margin"] for r in table["rows"]}
    assert gam["AW_QcRc_DeltaAct"] > max(gam["AW"], gam["AW_QcRc"])


def test_section_iv_weights_follow_the_rule(study):
    w = study.weights
    q, r = np.diag(w.Qc), np.diag(w.Rc)
    assert q.min() >= 1.0 and q.max() == pytest.approx(WEIGHT_SPAN)
    assert int(np.argmax(q)) == int(np.argmax(w.state_mismatch_rms))
    assert r[int(np.argmax(w.saturation_fraction))] == pytest.approx(WEIGHT_SPAN)


def test_table1_text(table):
    out = format_table1(table)
    assert "AW_QcRc_DeltaAct" in out and "1.6550" in out
    assert len(out.splitlines()) == 2 + len(DESIGNS) + 2


def test_table1_cli(capsys, table, study, monkeypatch):
    """The command prints the Study's table as JSON (the command's own fresh Study is run end
    to end by tests/test_packaging.py, from the installed wheel, and compared there)."""
    monkeypatch.setattr("aw.study.Study", lambda bench: study)
    assert main(["table1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["rows"]) == 3
    assert data["rows"] == json.loads(json.dumps(table["rows"]))


def test_simulate_cli_csv_header(tmp_path, study):
    path = tmp_path / "bench.json"
    write_json(path, study.bench.system)
    csv = tmp_path / "out.csv"
    proc = subprocess.run([sys.executable, "-m", "aw", "simulate", str(path), "--step", "0.1,0.05",
                           "--duration", "2", "--csv", str(csv)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert csv.read_text().splitlines()[0] == "t,r1,r2,y1,y2,uc1,uc2,up1,up2"
    summary = json.loads(proc.stdout)
    assert len(summary["iae"]) == 2
    bad = subprocess.run([sys.executable, "-m", "aw", "simulate", str(path), "--step", "x",
                          "--duration", "2"], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_table1_actuator_descriptions(table, study):
    """The actuator descriptions' rows: each description's figure in its JSON shape, and the
    cover of (31) by the weight re-derived on a dense grid from the printed coefficients."""
    w = np.logspace(-1, 6, 200_001)
    s = 1j * w
    ratios = []
    for (wn, z), ch in zip(((500.0, 0.4), (1000.0, 0.4)), table["rows"][0]["weighted"]["weight"],
                           strict=True):
        dev = np.abs(wn**2 / (s**2 + 2 * z * wn * s + wn**2) - 1.0)
        W = np.abs(np.polyval(ch["num"], s) / np.polyval(ch["den"], s))
        ratios.append((dev / W).max())
    assert abs(max(ratios) - table["actuator_cover_ratio"]) < 1e-6 * max(ratios)
    for row in table["rows"]:
        assert set(row["known_actuator"]) >= {"certified", "margin"}
        assert isinstance(row["known_actuator"]["certified"], bool)
        # the circle test with the paper's multiplier holds iff its frequency margin is < 0
        assert row["known_actuator"]["circle_certified"] == (row["known_actuator"]["margin"] < 0)
        assert row["structured_gamma"] >= row["gamma_margin"] * (1 - 1e-6)
        assert row["weighted"]["covers_actuator"] == (row["weighted"]["k"]
                                                      > table["actuator_cover_ratio"])
        assert len(row["weighted"]["weight"]) == 2
    wd = table["weighted_design"]
    assert np.array(wd["L"]).shape == (study.loop.n_controller, study.loop.m)
    assert wd["covers_actuator"] == (wd["k"] > table["actuator_cover_ratio"])
