"""The wheel: built from this checkout, installed on its own, it holds every module and the
bench data, and ``python -m aw table1 --json`` runs from it (not from the checkout).

Slow (a wheel build and one Table-I computation, about a minute): deselect with
``pytest -m "not slow"``. ``make test`` runs it.

The wheel is built from a copy of the working tree in a temporary directory rather than in the
checkout itself: an in-tree setuptools build writes ``build/`` and ``aw.egg-info/`` next to the
sources, and a module deleted or moved since the last build would stay in ``build/lib`` and be
shipped again. The copy is what ``pip wheel .`` at the repository root would see, minus caches.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO_ROOT = Path(__file__).resolve().parent.parent
PACKAGE = REPO_ROOT / "aw"
DATA_FILES = ("aw/data/bench_parameters.json", "aw/data/bench_ranges.json",
              "aw/data/torque_map.csv")
# Not part of a build: virtualenv, VCS, caches, earlier build outputs, the book's output.
_IGNORE = shutil.ignore_patterns(".venv", ".git", "_build", "build", "dist", "*.egg-info",
                                 "__pycache__", ".pytest_cache", ".ruff_cache",
                                 ".ipynb_checkpoints", "_recordings", "*.rrd", "*.pyc")


def _run(cmd: list[str], timeout: float, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)


def _isolated_env(target: Path) -> dict[str, str]:
    """Only the installed target on PYTHONPATH; no user site, no analytics."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    env.update(PYTHONPATH=str(target), PYTHONNOUSERSITE="1", PYTHONSAFEPATH="1",
               RERUN_ANALYTICS="false", MPLBACKEND="Agg", PIP_DISABLE_PIP_VERSION_CHECK="1")
    return env


# -P: neither the working directory nor a script's directory goes on sys.path; -s: no user site.
PYTHON = [sys.executable, "-P", "-s"]


def _reject_constant(name: str) -> None:
    raise ValueError(f"non-standard JSON constant {name}")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src") / "aw-src"
    shutil.copytree(REPO_ROOT, src, ignore=_IGNORE, symlinks=True)
    out = tmp_path_factory.mktemp("wheelhouse")
    proc = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                 "--no-index", "-q", "-w", str(out), "."], timeout=600, cwd=src,
                env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    wheels = sorted(out.glob("aw-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.fixture(scope="module")
def target(wheel, tmp_path_factory) -> Path:
    where = tmp_path_factory.mktemp("site")
    proc = _run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q",
                 "--target", str(where), str(wheel)], timeout=300,
                env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return where


def test_wheel_holds_every_module_and_the_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for data in DATA_FILES:
        assert data in names, f"{data} missing from {wheel.name}"
    assert "aw/py.typed" in names
    # Every module of the source tree ships (a subpackage without __init__.py would not), and
    # nothing else does (no stale module from an earlier build).
    source = {p.relative_to(REPO_ROOT).as_posix() for p in PACKAGE.rglob("*.py")
              if "__pycache__" not in p.parts}
    shipped = {n for n in names if n.startswith("aw/") and n.endswith(".py")}
    assert sorted(source - shipped) == [], "modules missing from the wheel"
    assert sorted(shipped - source) == [], "modules in the wheel but not in aw/"


def test_installed_package_is_the_one_imported(target, tmp_path):
    code = ("import json, sys, aw.cli\n"
            "print(json.dumps({n: getattr(m, '__file__', None) for n, m in sys.modules.items()"
            " if n == 'aw' or n.startswith('aw.')}))")
    proc = _run([*PYTHON, "-c", code], timeout=300, cwd=tmp_path,
                env=_isolated_env(target))
    assert proc.returncode == 0, proc.stderr
    files = json.loads(proc.stdout)
    assert "aw" in files
    for name, file in files.items():
        assert file is not None and Path(file).resolve().is_relative_to(target.resolve()), (
            f"{name} imported from {file}, not from the installed wheel in {target}")
    proc = _run([*PYTHON, "-m", "aw", "--help"], timeout=300, cwd=tmp_path,
                env=_isolated_env(target))
    assert proc.returncode == 0, proc.stderr
    assert "table1" in proc.stdout


@pytest.mark.xdist_group("study")
def test_installed_bench_and_design(target, tmp_path, default_study):
    """The README's promise, end to end from the installed wheel in another directory: the
    bench from the package data (parameters, torque map; trim, linearisation, H∞
    controller) gives this session's bench report (same code, same BLAS kernel: the same
    numbers), and ``python -m aw design`` designs its loop and writes a verified DESIGN.json.
    (``table1`` adds only the Study, which tests/test_study.py runs through the command.)"""
    code = ("import json\nfrom aw.bench import Bench\nb = Bench.default()\n"
            "print(json.dumps({'report': b.report, 'system': b.system}))")
    proc = _run([*PYTHON, "-c", code], timeout=600, cwd=tmp_path, env=_isolated_env(target))
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout, parse_constant=_reject_constant)
    def figures(report: dict) -> dict:  # the report's timings are not figures
        return {k: v for k, v in report.items() if not k.endswith("_seconds")}

    assert figures(got["report"]) == figures(json.loads(json.dumps(default_study.bench.report)))
    system = tmp_path / "bench.json"
    system.write_text(json.dumps(got["system"]))
    proc = _run([*PYTHON, "-m", "aw", "design", str(system), "--out", str(tmp_path / "D.json")],
                timeout=600, cwd=tmp_path, env=_isolated_env(target))
    assert proc.returncode == 0, proc.stderr
    design = json.loads((tmp_path / "D.json").read_text(), parse_constant=_reject_constant)
    assert design["verified"] is True
    assert len(design["L"]) == default_study.loop.n_controller
