"""Every failure path of ``python -m aw`` ends with its documented exit code and one line.

0 success; 1 infeasible LMIs; 2 bad input; 3 the solver could not decide, or a simulation
diverged; 4 an internal error. No traceback without ``--debug``, no warning lines, strict JSON
on stdout, and no output file left behind by a failed run. Each input here is written by hand
in the documented SYSTEM.json format; the expected code follows from the rule it breaks.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aw.cli import main

SISO = {"plant": {"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]},
        "controller": {"A": [[0.0]], "B": [[1.0]], "C": [[2.0]], "D": [[1.0]]},
        "saturation": {"lower": [-1.0], "upper": [1.0]}}
SISO_TEXT = json.dumps(SISO)


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, RERUN_ANALYTICS="false", PYTHONWARNINGS="default")
    return subprocess.run([sys.executable, "-m", "aw", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def run_here(capsys, *args: str) -> tuple[int, str]:
    """``main`` in this process: its exit code and stderr. The process-level parts (no
    traceback from the interpreter, no warning lines) are checked by the ``run`` tests."""
    code = main(list(args))
    return code, capsys.readouterr().err


def one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.fixture()
def siso(tmp_path: Path) -> Path:
    path = tmp_path / "sys.json"
    path.write_text(SISO_TEXT)
    return path


@pytest.mark.parametrize("name, text, expect", [
    ("int with 400 digits", SISO_TEXT.replace('[[-1.0]], "B"', '[[-1' + '0' * 400 + ']], "B"'),
     "digits"),
    ("int with 5000 digits", SISO_TEXT.replace('"C": [[1.0]]', '"C": [[' + '1' * 5000 + ']]', 1),
     "digits"),
    ("float overflow", SISO_TEXT.replace('[[-1.0]], "B"', '[[-1e400]], "B"'), "non-finite"),
    ("deep nesting", "[" * 100_000 + "]" * 100_000, "nested"),
    ("NaN literal", SISO_TEXT.replace('[[-1.0]], "B"', '[[NaN]], "B"'), "non-finite"),
])
def test_malformed_numbers_are_bad_input(tmp_path, capsys, name, text, expect):
    path = tmp_path / "bad.json"
    path.write_text(text)
    code, err = run_here(capsys, "design", str(path), "--out", str(tmp_path / "o.json"))
    assert code == 2, (name, err)
    assert expect in one_line(err)
    assert not (tmp_path / "o.json").exists()


def test_non_utf8_file_is_bad_input(tmp_path):
    """In a process of its own: the bytes reach the interpreter's own decoding too."""
    path = tmp_path / "bad.json"
    path.write_bytes(b'{"plant": "\xff\xfe"}')
    r = run("margin", str(path), "--gain", str(path), cwd=tmp_path)
    assert r.returncode == 2 and "UTF-8" in one_line(r.stderr)


def test_static_controller_is_rejected_clearly(tmp_path, capsys):
    obj = dict(SISO, controller={"A": [], "B": [], "C": [], "D": [[1.0]]})
    path = tmp_path / "static.json"
    path.write_text(json.dumps(obj))
    code, err = run_here(capsys, "design", str(path), "--out", str(tmp_path / "o.json"))
    assert code == 2 and "no states" in one_line(err)


@pytest.mark.parametrize("alpha", ["", "1", "1,2,3", "0,1", "-1,1", "1,inf", "a,b"])
def test_alpha_needs_two_positive_numbers(siso, tmp_path, alpha, capsys):
    code = main(["design", str(siso), "--robust", f"--alpha={alpha}",
                 "--out", str(tmp_path / "o.json")])
    assert code == 2
    assert "--alpha" in capsys.readouterr().err


def test_huge_weight_is_scaled_not_overflowed(siso, tmp_path, capsys):
    """--qc 1e160: the solver sees unit weights, so the bound is 1e160 × that of --qc 1."""
    assert main(["design", str(siso), "--out", str(tmp_path / "a.json")]) == 0
    assert main(["design", str(siso), "--qc", "1e160", "--out", str(tmp_path / "b.json")]) == 0
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("a.json", "b.json"))
    assert b["h2_bound"] == pytest.approx(1e160 * a["h2_bound"], rel=1e-9)
    assert b["L"] == a["L"]


def test_alpha_extremes_do_not_crash_the_solver(siso, tmp_path):
    """α = (1e300, 1) once drove Clarabel into a Rust panic; α is now normalised (only its
    ratio matters), so the design succeeds — and equals the one with α scaled down."""
    codes = [main(["design", str(siso), "--robust", "--alpha", a,
                   "--out", str(tmp_path / f"{i}.json")])
             for i, a in enumerate(["1e300,1e290", "1e10,1"])]
    assert codes == [0, 0]
    a, b = (json.loads((tmp_path / f"{i}.json").read_text()) for i in range(2))
    np.testing.assert_allclose(a["L"], b["L"], rtol=1e-9)


def test_stiff_loop_is_numerical_trouble_that_says_why(tmp_path, capsys):
    """G = 1/((1e6 s + 1)(1e-8 s + 1)) under the PI controller 10 (1e6 s + 1)/(1e6 s): the
    closed loop's poles span 1e-6 … 1e8, fourteen decades, and no Lyapunov matrix of one
    SDP resolves both in double precision. Exit 3, one line, naming the stiffness and the
    remedy (the threshold is aw.core.loop.STIFF_RATIO = 1e8)."""
    system = {"plant": {"A": [[-1e8, 0.0], [0.0, -1e-6]], "B": [[1.0], [1e-7]],
                        "C": [[-1e-6, 10.0]], "D": [[0.0]]},
              "controller": {"A": [[0.0]], "B": [[0.01]], "C": [[0.001]], "D": [[10.0]]},
              "saturation": {"lower": [-1.0], "upper": [1.0]}}
    path = tmp_path / "stiff.json"
    path.write_text(json.dumps(system))
    out = tmp_path / "o.json"
    code = main(["design", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3, err
    line = one_line(err)
    assert "numerical trouble" in line and "stiff" in line and "ratio 1e+14" in line
    assert "residualise" in line
    assert not out.exists()


def test_solver_panic_is_numerical_trouble_in_one_line(siso, tmp_path, monkeypatch, capsys):
    """A solver that raises a BaseException (as pyo3's PanicException is) maps to exit 3:
    Clarabel's solve panics both on the frequency route (whose failure leads to the SDP)
    and in the SDP."""
    import clarabel

    class Panic(BaseException):
        pass

    class Boom:
        def __init__(self, *a, **k):
            pass

        def solve(self):
            raise Panic("Eigval error: Eigen(1)")

    # the solver itself must run: no result read back from a solve cache
    monkeypatch.delenv("AW_SOLVE_CACHE", raising=False)
    monkeypatch.setattr(clarabel, "DefaultSolver", Boom)
    out = tmp_path / "o.json"
    code = main(["design", str(siso), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and "crashed" in err and "Panic" in err and "--solver" in err
    assert not out.exists()


def test_internal_error_is_exit_4_and_debug_prints_the_traceback(siso, tmp_path,
                                                                 monkeypatch, capsys):
    import aw.cli.commands

    def broken(*a, **k):
        raise ZeroDivisionError("something internal")

    monkeypatch.setattr(aw.cli.commands, "synthesise", broken)
    out = tmp_path / "o.json"
    assert main(["design", str(siso), "--out", str(out)]) == 4
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: ZeroDivisionError" in err
    assert "Traceback" not in err
    assert main(["design", str(siso), "--out", str(out), "--debug"]) == 4
    assert "Traceback" in capsys.readouterr().err


def test_out_is_checked_before_solving(siso, tmp_path, capsys):
    assert main(["design", str(siso), "--out", str(siso)]) == 2
    assert "also an input" in capsys.readouterr().err
    assert json.loads(siso.read_text()) == SISO  # the input is untouched
    assert main(["design", str(siso), "--out", str(tmp_path / "no" / "o.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["design", str(siso), "--out", str(tmp_path)]) == 2
    assert "directory" in capsys.readouterr().err


def test_stale_out_is_removed_on_failure(siso, tmp_path, capsys):
    out = tmp_path / "o.json"
    out.write_text('{"L": [[99.0]]}')
    assert main(["design", str(siso), "--robust", "--alpha", "1", "--out", str(out)]) == 2
    assert not out.exists()
    assert not list(tmp_path.glob(".o.json*"))  # no temporary file either


def test_unwritable_recording_is_bad_input(siso, tmp_path, capsys):
    code, err = run_here(capsys, "simulate", str(siso), "--step", "1", "--duration", "1",
                         "--rrd", "/proc/x.rrd")
    assert code == 2 and "cannot write" in one_line(err)


def test_diverging_simulation_is_an_error_not_nan(tmp_path, capsys):
    """An unstable-with-saturation loop: the plant 1/(s − 0)… is not allowed, so a stable
    plant with an AW gain of the wrong sign that makes the linear loop unstable: L = −1e3
    turns the controller's integrator into a fast unstable mode once saturated."""
    path = tmp_path / "sys.json"
    path.write_text(SISO_TEXT)
    gain = tmp_path / "g.json"
    gain.write_text(json.dumps({"L": [[-1e3]]}))
    csv = tmp_path / "t.csv"
    code = main(["simulate", str(path), "--gain", str(gain), "--step", "5",
                 "--duration", "20", "--csv", str(csv)])
    cap = capsys.readouterr()
    assert code == 3 and "diverged" in cap.err
    assert cap.out == "" and not csv.exists()


def test_warnings_never_reach_stderr(siso, tmp_path):
    r = run("margin", str(siso), "--gain", str(_design(siso, tmp_path)), cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == ""
    json.loads(r.stdout)  # strict JSON


def _design(siso: Path, tmp_path: Path) -> Path:
    out = tmp_path / "d.json"
    assert main(["design", str(siso), "--out", str(out)]) == 0
    return out


def test_messages_show_numbers_not_numpy_reprs(siso, tmp_path, monkeypatch, capsys):
    import aw.cli.commands

    def bad(*a, **k):
        value = (np.float64(-1.0), 2.0)
        raise aw.cli.commands.AWInputError(f"alpha must be positive, got {value!r}")

    monkeypatch.setattr(aw.cli.commands, "synthesise", bad)
    assert main(["design", str(siso), "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert "np.float64" not in err and "(-1.0, 2.0)" in err
