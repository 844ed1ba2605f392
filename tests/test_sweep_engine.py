"""The sweep engine: aw.study.sweep.store, aw.study.sweep.runner and ``python -m aw sweep``.

The point functions are the cheap real ones of ``tests/sweep_points.py`` (a damped loop at a
Sobol point), not the study. One LocalCluster of two workers is shared by the in-process tests
(module fixture); the command-line tests start their own local cluster, and the scheduler
test a ``dask scheduler`` and a ``dask worker`` as separate processes on 127.0.0.1. Every
process started here is stopped here (terminate, wait, kill on timeout).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import dask
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import sweep_points as sp
from distributed import Client

from aw.cli import main
from aw.errors import AWInputError
from aw.study.sweep.runner import BLAS_ENV, local_cluster, run_sweep
from aw.study.sweep.store import (
    BASE_COLUMNS,
    SweepJournal,
    SweepSchema,
    consolidate,
    done_indices,
    journal_dir,
    read_sweep,
)

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
BIN = Path(sys.executable).parent
ENGINE_COLUMNS = [name for name, _, _ in BASE_COLUMNS]
VOLATILE = {"seconds", "pid", "worker"}  # differ between two computations of a point


def _reject_constant(name: str) -> None:
    raise ValueError(f"non-standard JSON constant {name}")


def _values(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in VOLATILE}


def _stop(proc: subprocess.Popen, timeout: float = 10.0, group: bool = False) -> None:
    """Terminate ``proc`` (its process group if it leads one), wait, kill on timeout."""
    def send(sig: int) -> None:
        try:
            if group:
                os.killpg(proc.pid, sig)
            elif proc.poll() is None:
                proc.send_signal(sig)
        except (ProcessLookupError, PermissionError):
            pass

    if proc.poll() is None or group:
        send(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            send(signal.SIGKILL)
            proc.wait(timeout=timeout)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("sweep-scratch")


@pytest.fixture(scope="module")
def client(scratch):
    """Two local workers, started while this process asks for 3 BLAS threads (the workers
    must get 1 anyway); a worker may die once per task (allowed-failures 1)."""
    loud = {k: "3" for k in BLAS_ENV}
    with pytest.MonkeyPatch.context() as mp:
        for k, v in loud.items():
            mp.setenv(k, v)
        with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
            cluster = local_cluster(2, env={"AW_SWEEP_TEST_DIR": str(scratch),
                                            "PYTHONPATH": str(TESTS)})
    c = Client(cluster, set_as_default=False)
    try:
        yield c
    finally:
        c.close(timeout=10)
        cluster.close(timeout=20)


def _run(fn, indices, out, client, seed=7, **kw):
    return run_sweep(fn, indices, out=out, seed=seed, scheduler=client, progress=False,
                     **kw)


# ---------------------------------------------------------------------- the engine


def test_a_point_is_deterministic_in_index_and_seed(client, tmp_path):
    assert sp.oscillator_point(5, 7) == sp.oscillator_point(5, 7)
    assert sp.oscillator_point(5, 7) != sp.oscillator_point(5, 8)
    assert sp.oscillator_point(5, 7) != sp.oscillator_point(6, 7)
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    _run(sp.oscillator_point, range(4), a, client)
    _run(sp.oscillator_point, [3, 1, 2, 0], b, client)
    rows_a, rows_b = read_sweep(a).to_pylist(), read_sweep(b).to_pylist()
    assert [_values(r) for r in rows_a] == [_values(r) for r in rows_b]
    for row in rows_a:  # the workers compute what this process computes
        expected = sp.oscillator_point(row["index"], 7)
        assert {k: row[k] for k in expected} == expected
        assert row["ok"] is True and row["error"] is None and row["seed"] == 7


def test_resume_computes_only_the_new_points(client, scratch, tmp_path):
    out, seed = tmp_path / "resume.parquet", 11
    counter = scratch / f"count-{seed}"
    first = _run(sp.counting_point, range(3), out, client, seed=seed)
    assert (first.computed, first.skipped, first.rows) == (3, 0, 3)
    before = read_sweep(out).to_pylist()
    second = _run(sp.counting_point, range(5), out, client, seed=seed)
    assert (second.computed, second.skipped, second.rows) == (2, 3, 5)
    assert sorted(int(x) for x in counter.read_text().split()) == [0, 1, 2, 3, 4]
    after = read_sweep(out).to_pylist()
    assert after[:3] == before  # untouched, wall times and pids included
    third = _run(sp.counting_point, range(5), out, client, seed=seed)
    assert (third.computed, third.skipped, third.workers) == (0, 5, 0)
    assert len(counter.read_text().split()) == 5


def test_a_failing_point_is_a_row_with_its_error(client, tmp_path):
    out = tmp_path / "fail.parquet"
    summary = _run(sp.failing_point, range(6), out, client)
    assert (summary.computed, summary.failed, summary.rows) == (6, 2, 6)
    rows = {r["index"]: r for r in read_sweep(out).to_pylist()}
    for i in (1, 4):
        assert rows[i]["ok"] is False
        assert rows[i]["error"] == f"ValueError: point {i} cannot be computed"
        assert all(rows[i][k] is None for k in sp.FIELDS)
        assert rows[i]["seconds"] >= 0 and rows[i]["pid"] > 0
    for i in (0, 2, 3, 5):
        assert rows[i]["ok"] is True and rows[i]["error"] is None
        assert rows[i]["wn"] == sp.oscillator_point(i, 7)["wn"]
    assert done_indices(out) == set(range(6))
    assert done_indices(out, include_failed=False) == {0, 2, 3, 5}
    # the failed points are skipped on resume, unless asked for again
    assert _run(sp.failing_point, range(6), out, client).computed == 0
    again = _run(sp.failing_point, range(6), out, client, retry_failed=True)
    assert (again.computed, again.failed, again.rows) == (2, 2, 6)


def test_inferred_schema_and_rows_that_do_not_fit(client, tmp_path):
    out = tmp_path / "raw.parquet"
    summary = _run(sp.raw_point, range(5), out, client)
    assert (summary.computed, summary.failed) == (5, 2)
    table = pq.read_table(out)
    types = {f.name: f.type for f in table.schema}
    assert types["x"] == pa.float64() and types["n"] == pa.float64()  # widened by 2.5
    assert types["flag"] == pa.bool_() and types["claim_C3"] == pa.bool_()
    assert types["note"] == pa.string()
    rows = {r["index"]: r for r in table.to_pylist()}
    assert rows[1]["ok"] is False
    assert rows[1]["error"] == "ValueError: the point function returned index=99 for index 1"
    assert rows[3]["ok"] is False
    assert rows[3]["error"].startswith("SchemaError: field 'claim_C3' has type bool")
    assert rows[3]["seconds"] == 0.5 and rows[3]["x"] is None  # engine columns kept
    assert [rows[i]["n"] for i in (0, 2, 4)] == [0.0, 2.5, 4.0]
    assert rows[4]["flag"] is False and rows[4]["claim_C3"] is None
    assert rows[0]["note"] == "first" and rows[2]["note"] is None
    assert all(r["seconds"] == 0.5 and r["seed"] == 7 for i, r in rows.items() if i != 1)


def test_keyboard_interrupt_keeps_every_finished_row(client, tmp_path):
    out, seen = tmp_path / "ctrl-c.parquet", []

    def interrupt_on_second(row: dict) -> None:
        seen.append(row["index"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    summary = _run(sp.slow_point, range(12), out, client, on_row=interrupt_on_second)
    assert summary.interrupted and summary.computed == 2 and summary.lost == 10
    assert not journal_dir(out).exists()  # consolidated
    table = pq.read_table(out)  # one readable Parquet file
    assert sorted(table["index"].to_pylist()) == sorted(seen)
    first = table.to_pylist()
    rest = _run(sp.slow_point, range(12), out, client)
    assert (rest.computed, rest.skipped, rest.rows) == (10, 2, 12)
    rows = {r["index"]: r for r in read_sweep(out).to_pylist()}
    assert [rows[r["index"]] for r in first] == first


def test_a_killed_worker_loses_no_row(client, scratch, tmp_path):
    out = tmp_path / "killed-once.parquet"
    summary = _run(sp.killing_point, range(4), out, client, seed=20)
    assert (scratch / "killed-20-1").exists()  # index 1 did kill its worker
    assert (summary.computed, summary.failed, summary.lost) == (4, 0, 0)
    assert all(read_sweep(out)["ok"].to_pylist())
    # a point that kills every worker it runs on ends as a failed row (KilledWorker once it
    # has killed more workers than allowed); the other points are computed, unless one of
    # them shared the dying worker as often (Dask then blames it too), and every row is kept
    out = tmp_path / "killed-always.parquet"
    summary = _run(sp.killing_point, range(4), out, client, seed=21)
    assert (summary.computed, summary.lost) == (4, 0)
    rows = {r["index"]: r for r in read_sweep(out).to_pylist()}
    assert rows[1]["ok"] is False and rows[1]["error"].startswith("KilledWorker")
    for i in (0, 2, 3):
        assert rows[i]["ok"] or rows[i]["error"].startswith("KilledWorker")
        if rows[i]["ok"]:
            assert rows[i]["wn"] == sp.oscillator_point(i, 21)["wn"]
    assert summary.failed == sum(not r["ok"] for r in rows.values())


def test_a_point_function_the_workers_cannot_import_is_refused(client, tmp_path,
                                                                monkeypatch):
    (tmp_path / "only_here_points.py").write_text(
        "def point(index, seed):\n    return {'x': float(index)}\n")
    monkeypatch.syspath_prepend(str(tmp_path))  # this process only, not the workers
    import only_here_points

    out = tmp_path / "refused.parquet"
    with pytest.raises(AWInputError, match="cannot import only_here_points"):
        _run(only_here_points.point, range(2), out, client)
    assert not out.exists() and not journal_dir(out).exists()


def test_blas_threads_are_pinned_in_the_workers(client, tmp_path):
    """Created while this process had OMP/OPENBLAS/MKL_NUM_THREADS=3, the workers start with
    1 (their initial environment, /proc/self/environ) and threadpoolctl sees one thread in
    every BLAS library loaded (numpy's and scipy's OpenBLAS)."""
    out = tmp_path / "blas.parquet"
    _run(sp.blas_point, range(4), out, client)
    rows = read_sweep(out).to_pylist()
    assert len({r["pid"] for r in rows}) >= 1
    for row in rows:
        assert row["ok"], row["error"]
        assert row["blas_libraries"] >= 1 and row["blas_max_threads"] == 1
        assert (row["omp_env"], row["openblas_env"], row["mkl_env"]) == ("1", "1", "1")
        if row["start_env"] != "?":
            assert row["start_env"] == ("OMP_NUM_THREADS=1,OPENBLAS_NUM_THREADS=1,"
                                        "MKL_NUM_THREADS=1")
        assert str(TESTS) in row["pythonpath"].split(os.pathsep)


# ---------------------------------------------------------------------- the store


def test_parquet_schema_and_metadata(client, tmp_path):
    out = tmp_path / "schema.parquet"
    _run(sp.oscillator_point, range(3), out, client, seed=5,
         metadata={"command": "python -m aw sweep --points 3", "note": {"a": 1}})
    schema = pq.read_schema(out)
    assert schema.names == ENGINE_COLUMNS + list(sp.FIELDS)
    expected = {"index": pa.int64(), "seed": pa.int64(), "ok": pa.bool_(),
                "error": pa.string(), "seconds": pa.float64(), "pid": pa.int64(),
                "worker": pa.string(), "code_version": pa.string(), "wn": pa.float64(),
                "zeta": pa.float64(), "gain": pa.float64(), "decay": pa.float64(),
                "overshoot": pa.float64(), "n_unstable": pa.int64(), "regime": pa.string(),
                "claim_C1": pa.bool_(), "claim_C2": pa.bool_()}
    assert {f.name: f.type for f in schema} == expected
    assert not schema.field("index").nullable and not schema.field("ok").nullable
    assert all(schema.field(n).nullable for n in schema.names if n not in ("index", "ok"))
    meta = {k.decode(): v.decode() for k, v in schema.metadata.items()}
    assert {"aw_sweep_format", "code_version", "seed", "command", "created"} <= set(meta)
    assert meta["seed"] == "5" and meta["aw_sweep_format"] == "1"
    assert meta["command"] == "python -m aw sweep --points 3"
    assert json.loads(meta["note"]) == {"a": 1}
    assert meta["code_version"]
    table = pq.read_table(out)
    assert set(table["code_version"].to_pylist()) == {meta["code_version"]}
    assert table["index"].to_pylist() == [0, 1, 2]
    # a stored sweep is resumed only with its seed and its fields
    with pytest.raises(AWInputError, match="seed 5"):
        _run(sp.oscillator_point, range(3), out, client, seed=6)
    with pytest.raises(AWInputError, match="stored as double"):
        _run(sp.oscillator_point, range(3), out, client, seed=5,
             fields={**sp.FIELDS, "wn": "int"})


def test_journal_survives_a_killed_main_process_and_a_half_consolidation(tmp_path):
    out = tmp_path / "j.parquet"
    schema = SweepSchema({"x": "float", "claim_C1": "bool"})
    journal = SweepJournal(out, seed=1, schema=schema, metadata={"command": "test"})
    with journal:
        for i in range(3):
            journal.write({"index": i, "ok": True, "x": i / 3, "claim_C1": None})
        parts = sorted(journal_dir(out).glob("*.parquet"))
        assert len(parts) == 3 and not out.exists()
        # a killed main process: only the journal; every row is there
        assert done_indices(out) == {0, 1, 2}
        assert read_sweep(out)["x"].to_pylist() == [0.0, 1 / 3, 2 / 3]
        saved = parts[0].read_bytes()
        (journal_dir(out) / ".tmp-half-written").write_bytes(b"PAR1 garbage")
        journal.consolidate()
        assert not list(journal_dir(out).iterdir())
        # a crash between writing OUT and deleting the parts: the row is in both places
        parts[0].write_bytes(saved)
        journal.write({"index": 1, "ok": False, "error": "RuntimeError: again"})
        table = read_sweep(out)
        assert table["index"].to_pylist() == [0, 1, 2]  # one row per index, the latest
        assert table["ok"].to_pylist() == [True, False, True]
    assert not journal_dir(out).exists()
    assert pq.read_table(out).num_rows == 3
    assert consolidate(out) == 3


def test_rows_are_checked_against_the_schema():
    schema = SweepSchema({"x": "float", "n": int, "claim_C1": "bool", "s": "str"})
    row = schema.conform({"index": 0, "ok": True, "x": 1, "n": 2, "claim_C1": None})
    assert row["x"] == 1.0 and isinstance(row["x"], float) and row["s"] is None
    for bad in ({"n": 2.0}, {"x": True}, {"claim_C1": 1}, {"s": 3}, {"y": 1.0},
                {"x": [1.0]}):
        with pytest.raises(ValueError):
            schema.conform({"index": 0, "ok": True, **bad})
    with pytest.raises(AWInputError, match="reserved"):
        SweepSchema({"seconds": "float"})
    with pytest.raises(AWInputError, match="not one of"):
        SweepSchema({"x": "complex"})


def test_an_existing_non_sweep_file_is_refused(tmp_path):
    out = tmp_path / "other.parquet"
    pq.write_table(pa.table({"a": [1]}), out)
    with pytest.raises(AWInputError, match="not a sweep file"):
        with SweepJournal(out, seed=0, schema=SweepSchema()):
            pass


def test_a_sweep_is_written_by_one_process_at_a_time(tmp_path):
    out = tmp_path / "locked.parquet"
    with SweepJournal(out, seed=0, schema=SweepSchema()):
        with pytest.raises(AWInputError, match="another process"):
            with SweepJournal(out, seed=0, schema=SweepSchema()):
                pass


# ---------------------------------------------------------------------- command line


def _cli_env(scratch: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(TESTS), AW_SWEEP_TEST_DIR=str(scratch),
               RERUN_ANALYTICS="false")
    return env


def _sweep_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "aw", "sweep", *args]


def _run_with_terminal_stderr(cmd: list[str], timeout: float, **kw) -> tuple[int, str, str]:
    """Run ``cmd`` with stderr on a pseudo-terminal of 100 columns: (code, stdout, stderr)."""
    import fcntl
    import pty
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # EIO: the terminal's last writer is gone
                return
            if not chunk:
                return
            chunks.append(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=slave, **kw)
    os.close(slave)
    try:
        stdout, _ = proc.communicate(timeout=timeout)
    finally:
        _stop(proc)
        reader.join(timeout=10)
        os.close(master)
    return proc.returncode, stdout.decode(), b"".join(chunks).decode(errors="replace")


def test_cli_local_cluster_with_two_workers_and_a_progress_bar(scratch, tmp_path):
    out = tmp_path / "cli.parquet"
    code, stdout, stderr = _run_with_terminal_stderr(
        _sweep_cmd("--points", "6", "--seed", "2", "--out", str(out), "--workers", "2",
                   "--point-function", "sweep_points:slow_point"),
        timeout=120, cwd=tmp_path, env=_cli_env(scratch))
    assert code == 0, stderr
    assert "Traceback" not in stderr
    assert re.search(r"sweep: 100%.*6/6", stderr), stderr  # the bar, on the terminal
    summary = json.loads(stdout, parse_constant=_reject_constant)
    assert summary["workers"] == 2 and summary["computed"] == 6 and summary["rows"] == 6
    table = pq.read_table(out)
    assert table["index"].to_pylist() == list(range(6))
    assert len(set(table["pid"].to_pylist())) == 2  # both workers computed points
    assert len(set(table["worker"].to_pylist())) == 2
    meta = {k.decode(): v.decode() for k, v in table.schema.metadata.items()}
    assert meta["command"].startswith("python -m aw sweep --points 6 --seed 2 --out ")
    assert meta["point_function"] == "sweep_points:slow_point"
    assert [_values(r) for r in table.to_pylist()] == [
        _values(r) for r in read_sweep(out).to_pylist()]
    for row in table.to_pylist():
        assert row["wn"] == sp.oscillator_point(row["index"], 2)["wn"]


def test_cli_ctrl_c_keeps_the_finished_rows(scratch, tmp_path):
    """Ctrl-C as a terminal sends it: SIGINT to the whole process group (the command and its
    worker processes), once the first row is stored."""
    out = tmp_path / "sigint.parquet"
    # as from a terminal: SIGINT at its default (a test process may have it ignored, e.g. an
    # xdist worker after a local cluster was started in it, and a child inherits that)
    proc = subprocess.Popen(_sweep_cmd("--points", "60", "--seed", "3", "--out", str(out),
                                       "--point-function", "sweep_points:slow_point"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path, env=_cli_env(scratch), start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 60
        while not list(journal_dir(out).glob("*.parquet")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no row within 60 s"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        _stop(proc, group=True)
    assert proc.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aw: interrupted: "), stderr
    summary = json.loads(stdout)
    assert summary["interrupted"] and 1 <= summary["rows"] < 60
    assert not journal_dir(out).exists()
    table = pq.read_table(out)
    assert table.num_rows == summary["rows"] and all(table["ok"].to_pylist())


def test_cli_bad_arguments_exit_2_in_one_line(tmp_path, capsys, monkeypatch):
    out = str(tmp_path / "x.parquet")
    cases = [["--points", "0", "--seed", "1", "--out", out],
             ["--points", "3", "--seed", "-1", "--out", out],
             ["--points", "three", "--seed", "1", "--out", out],
             ["--points", "3", "--seed", "1", "--out", out, "--workers", "0"],
             ["--points", "3", "--seed", "1", "--out", out, "--workers", "2",
              "--scheduler", "tcp://127.0.0.1:1"],
             ["--points", "3", "--seed", "1", "--out", out, "--point-function", "nocolon"],
             ["--points", "3", "--seed", "1", "--out", out,
              "--point-function", "no_such_module_here:f"],
             ["--points", "3", "--seed", "1", "--out", out,
              "--point-function", "sweep_points:no_such_function"],
             ["--points", "3", "--seed", "1", "--out", str(tmp_path / "no" / "x.parquet"),
              "--point-function", "sweep_points:oscillator_point"]]
    for args in cases:
        assert _exit_code(["sweep", *args]) == 2, args
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and err.startswith("aw: "), (args, err)
    # the study point function missing (or broken): exit 4, one line
    monkeypatch.setattr("aw.cli.sweep.STUDY_POINT", "aw.study.sweep.no_such_point:study_point")
    assert main(["sweep", "--points", "3", "--seed", "1", "--out", out]) == 4
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("aw: internal error: ")


def _exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse
        return int(exc.code)


def _read_address(proc: subprocess.Popen, lines: list[str], timeout: float) -> str:
    """The scheduler's address from its log (stderr), read in a thread."""
    found = threading.Event()
    address: list[str] = []

    def reader() -> None:
        for line in proc.stderr:
            lines.append(line)
            m = re.search(r"Scheduler at:\s+(tcp://127\.0\.0\.1:\d+)", line)
            if m and not address:
                address.append(m.group(1))
                found.set()

    threading.Thread(target=reader, daemon=True).start()
    if not found.wait(timeout):
        raise AssertionError("no scheduler address within "
                             f"{timeout} s:\n{''.join(lines)}")
    return address[0]


def test_cli_against_a_scheduler_and_a_worker_in_separate_processes(scratch, tmp_path):
    dask_cli = shutil.which("dask", path=str(BIN)) or str(BIN / "dask")
    env = _cli_env(scratch)
    env["OMP_NUM_THREADS"] = "2"  # the worker is told 2; the engine's plugin makes it 1
    log: list[str] = []
    scheduler = subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port",
                                  "0", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 cwd=tmp_path, env=env)
    worker = None
    try:
        address = _read_address(scheduler, log, timeout=60)
        worker = subprocess.Popen([dask_cli, "worker", address, "--nthreads", "1",
                                   "--nworkers", "1", "--host", "127.0.0.1",
                                   "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
                                  stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, cwd=tmp_path, env=env)
        out = tmp_path / "remote.parquet"
        proc = subprocess.run(_sweep_cmd("--points", "3", "--seed", "4", "--out", str(out),
                                         "--scheduler", address, "--point-function",
                                         "sweep_points:blas_point"),
                              capture_output=True, text=True, timeout=120, cwd=tmp_path,
                              env=env)
        assert proc.returncode == 0, proc.stderr
        summary = json.loads(proc.stdout, parse_constant=_reject_constant)
        assert summary["workers"] == 1 and summary["rows"] == 3
        rows = read_sweep(out).to_pylist()
        assert [r["index"] for r in rows] == [0, 1, 2]
        assert len({r["worker"] for r in rows}) == 1 and rows[0]["worker"].startswith(
            "tcp://127.0.0.1:")
        assert all(r["ok"] and r["blas_max_threads"] == 1 and r["omp_env"] == "1"
                   for r in rows)
        if rows[0]["start_env"] != "?":
            assert "OMP_NUM_THREADS=2" in rows[0]["start_env"]  # pinned by the plugin
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)


def test_the_watchdog_cancels_pending_points_when_no_worker_is_left():
    """A cluster with no worker (the nannies did not restart a crash) would leave
    ``as_completed`` waiting forever: after the grace the pending futures are cancelled."""
    import threading

    from aw.study.sweep.runner import _no_worker_watchdog

    class Cluster:
        def __init__(self, workers):
            self.workers, self.cancelled = workers, []

        def scheduler_info(self, n_workers=-1):
            return {"workers": dict.fromkeys(range(self.workers))}

        def cancel(self, futures):
            self.cancelled += futures

    empty, busy = Cluster(0), Cluster(2)
    for cluster, expected in ((empty, ["f1", "f2"]), (busy, [])):
        stop = threading.Event()
        t = threading.Thread(target=_no_worker_watchdog,
                             args=(cluster, {"a": "f1", "b": "f2"}, 0.2, stop))
        t.start()
        t.join(timeout=1.5)
        stop.set()
        t.join()
        assert cluster.cancelled == expected
