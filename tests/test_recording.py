"""Tests of aw.io.recording: rerun .rrd files of the traces of one figure.

Round trip precision: values come back bit-for-bit (stored as float64); times are stored as
whole nanoseconds, so they come back as round(t * 1e9) / 1e9 exactly, within 1e-9 s of t.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import rerun.blueprint as rrb

from aw.errors import AWInputError, NonFiniteError
from aw.io import recording as rec
from aw.sim.traces import SimulationResult

FIGURE = "fig5"


@pytest.fixture(autouse=True)
def _no_analytics(monkeypatch: pytest.MonkeyPatch) -> None:
    """rerun 0.41 reads no RERUN_ANALYTICS variable: its CLI skips analytics when CI is set."""
    monkeypatch.setenv("CI", "true")
    monkeypatch.delenv("FORCE_RERUN_ANALYTICS", raising=False)


def make_result(
    n: int = 1000,
    *,
    phase: float = 0.0,
    p: int = 1,
    m: int = 2,
    n_c: int = 3,
    labels: dict[str, list[str]] | None = None,
    u_act: bool = True,
    u_hat: bool = True,
) -> SimulationResult:
    """Synthetic traces: sines of distinct frequencies, saturation by clipping."""
    t = np.linspace(0.0, 5.0, n)

    def sines(k: int, offset: float) -> np.ndarray:
        return np.sin(np.outer(t, 1.0 + np.arange(k)) + phase + offset)

    u_c = 2.0 * sines(m, 0.3)
    return SimulationResult(
        t=t,
        r=np.sign(sines(p, 0.0)),
        y=sines(p, 0.1),
        u_c=u_c,
        u_p=np.clip(u_c, -1.0, 1.0),
        x_c=sines(n_c, 0.7),
        u_act=0.9 * u_c if u_act else None,
        u_hat=np.clip(u_c, -1.0, 1.0) + 0.01 if u_hat else None,
        labels={} if labels is None else labels,
    )


def engine_results() -> dict[str, SimulationResult]:
    labels = {"y": ["shaft torque"], "u": ["throttle", "wastegate"]}
    return {
        "AW_QcRc": make_result(labels=labels),
        "noAW": make_result(phase=0.5, labels=labels, u_act=False, u_hat=False),
    }


def write(tmp_path: Path, results: dict[str, SimulationResult], name: str = "f.rrd", **kw):
    """Write, and check that every file written passes `rerun rrd verify`."""
    kw.setdefault("recording_id", "fig5-test")
    path = rec.write_recording(tmp_path / name, figure=FIGURE, results=results, **kw)
    rec.verify_recording(path)
    return path


def expected_series(results: dict[str, SimulationResult]) -> dict[str, tuple[np.ndarray, ...]]:
    out = {}
    for design, res in results.items():
        for signal in (*rec.OUTPUT_SIGNALS, *rec.INPUT_SIGNALS, rec.STATE_SIGNAL):
            data = getattr(res, signal)
            if data is None:
                continue
            for j, label in enumerate(rec.channel_labels(res, signal)):
                out[rec.entity_path(FIGURE, design, signal, label)] = (res.t, data[:, j])
    return out


# --- writing, verifying, reading back -------------------------------------------------


def test_round_trip_gives_the_samples_written(tmp_path: Path) -> None:
    results = engine_results()
    back = rec.read_recording(write(tmp_path, results))
    expected = expected_series(results)
    assert set(back) == set(expected)
    # 2 designs x (r, y) + AW: 4 input signals x 2 + noAW: 2 x 2 + 3 states each
    assert len(back) == 2 * 2 + 8 + 4 + 2 * 3
    for key, (t, values) in expected.items():
        t_back, v_back = back[key]
        assert v_back.dtype == np.float64 and t_back.dtype == np.float64
        np.testing.assert_array_equal(v_back, values)  # float64, bit-for-bit
        np.testing.assert_array_equal(t_back, np.rint(t * 1e9) / 1e9)  # whole nanoseconds
        np.testing.assert_allclose(t_back, t, rtol=0.0, atol=1e-9)


def test_entity_paths_follow_figure_design_signal_channel(tmp_path: Path) -> None:
    back = rec.read_recording(write(tmp_path, engine_results()))
    assert "/fig5/AW_QcRc/y/shaft\\ torque" in back
    assert "/fig5/AW_QcRc/u_hat/wastegate" in back
    assert "/fig5/noAW/controller_states/ch2" in back
    assert not any("/noAW/u_act/" in key or "/noAW/u_hat/" in key for key in back)


def test_missing_labels_fall_back_to_ch_numbers(tmp_path: Path) -> None:
    results = {"D": make_result(p=2, m=1, n_c=0, u_act=False)}
    back = rec.read_recording(write(tmp_path, results))
    assert set(back) == {
        "/fig5/D/r/ch0",
        "/fig5/D/r/ch1",
        "/fig5/D/y/ch0",
        "/fig5/D/y/ch1",
        "/fig5/D/u_c/ch0",
        "/fig5/D/u_p/ch0",
        "/fig5/D/u_hat/ch0",
    }


def test_x_c_is_optional(tmp_path: Path) -> None:
    base = make_result(labels={"y": ["speed"], "u": ["valve", "fuel"]})
    results = {"D": SimulationResult(**{**base.__dict__, "x_c": None})}
    back = rec.read_recording(write(tmp_path, results))
    assert not any("controller_states" in key for key in back)
    assert [title for title, _ in rec.default_panels(FIGURE, results)] == ["speed", "valve", "fuel"]


def test_labels_with_spaces_slashes_and_unicode_are_one_path_part(tmp_path: Path) -> None:
    labels = {"y": ["p/2 (bar)"], "u": ["Ventil ö", "wastegate.pos"], "x_c": ["a", "b b", "c"]}
    results = {"AW Q/R": make_result(labels=labels)}
    back = rec.read_recording(write(tmp_path, results))
    assert set(back) == set(expected_series(results))
    assert rec.entity_path(FIGURE, "AW Q/R", "y", "p/2 (bar)") in back
    assert rec.entity_path(FIGURE, "AW Q/R", "x_c", "b b").endswith("/controller_states/b\\ b")


def test_repeated_time_stamps_are_kept_in_order(tmp_path: Path) -> None:
    res = make_result(n=6, m=1, n_c=1)
    t = np.array([0.0, 0.1, 0.1, 0.2, 0.3, 0.3])
    res = SimulationResult(**{**res.__dict__, "t": t})
    back = rec.read_recording(write(tmp_path, {"D": res}))
    t_back, y_back = back["/fig5/D/y/ch0"]
    np.testing.assert_allclose(t_back, t, atol=1e-9)
    np.testing.assert_array_equal(y_back, res.y[:, 0])


def test_stats_report_size_ids_and_counts(tmp_path: Path) -> None:
    results = engine_results()
    path = write(tmp_path, results, application_id="aw-tests")
    stats = rec.recording_stats(path)
    assert stats["size_bytes"] == os.path.getsize(path) > 0
    assert stats["application_id"] == "aw-tests"
    assert stats["recording_id"] == "fig5-test"
    assert stats["entities"] == len(expected_series(results))
    assert stats["samples"] == 1000 * stats["entities"]
    assert stats["views"] == len(rec.default_panels(FIGURE, results))


def test_recording_id_is_stable_across_writes(tmp_path: Path) -> None:
    results = engine_results()
    a = write(tmp_path, results, "a.rrd", recording_id="aw-fig5-v1")
    b = write(tmp_path, results, "b.rrd", recording_id="aw-fig5-v1")
    c = write(tmp_path, results, "c.rrd", recording_id="aw-fig5-v2")
    ids = [rec.recording_stats(p)["recording_id"] for p in (a, b, c)]
    assert ids == ["aw-fig5-v1", "aw-fig5-v1", "aw-fig5-v2"]
    back_a, back_b = rec.read_recording(a), rec.read_recording(b)
    assert back_a.keys() == back_b.keys()
    for key in back_a:
        np.testing.assert_array_equal(back_a[key][1], back_b[key][1])


def test_overwrites_an_existing_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    write(tmp_path, engine_results())
    path = write(tmp_path, {"only": make_result(m=1)})
    assert all(key.startswith("/fig5/only/") for key in rec.read_recording(path))
    assert [p.name for p in tmp_path.iterdir()] == ["f.rrd"]


# --- blueprint --------------------------------------------------------------------------


def test_default_panels_one_per_channel_across_designs() -> None:
    panels = rec.default_panels(FIGURE, engine_results())
    assert [title for title, _ in panels] == [
        "shaft torque",
        "throttle",
        "wastegate",
        "controller states",
    ]
    torque = dict(panels)["shaft torque"]
    assert torque == [
        "/fig5/AW_QcRc/r/shaft\\ torque",
        "/fig5/AW_QcRc/y/shaft\\ torque",
        "/fig5/noAW/r/shaft\\ torque",
        "/fig5/noAW/y/shaft\\ torque",
    ]
    throttle = dict(panels)["throttle"]
    assert throttle == [
        "/fig5/AW_QcRc/u_c/throttle",
        "/fig5/AW_QcRc/u_p/throttle",
        "/fig5/AW_QcRc/u_act/throttle",
        "/fig5/AW_QcRc/u_hat/throttle",
        "/fig5/noAW/u_c/throttle",
        "/fig5/noAW/u_p/throttle",
    ]
    assert len(dict(panels)["controller states"]) == 6


def test_default_blueprint_is_a_grid_of_time_series_views() -> None:
    blueprint = rec.default_blueprint(FIGURE, engine_results())
    assert isinstance(blueprint, rrb.Blueprint)
    grid = blueprint.root_container
    assert isinstance(grid, rrb.Grid)
    assert len(grid.contents) == 4
    assert all(isinstance(view, rrb.TimeSeriesView) for view in grid.contents)


def test_blueprint_is_stored_in_the_file(tmp_path: Path) -> None:
    results = engine_results()
    path = write(tmp_path, results)
    assert rec.read_blueprint(path) == rec.default_panels(FIGURE, results)


def test_blueprint_is_sent_as_active_and_default(tmp_path: Path) -> None:
    printed = rec._run_cli("rrd", "print", str(write(tmp_path, engine_results())))
    assert printed.returncode == 0, printed.stderr
    assert "BlueprintActivationCommand" in printed.stdout
    assert "make_active: true, make_default: true" in printed.stdout


def test_custom_panels_replace_the_default(tmp_path: Path) -> None:
    panels = [
        ("torque, AW only", ["/fig5/AW_QcRc/y/shaft\\ torque"]),
        ("everything of noAW", ["/fig5/noAW/**"]),
    ]
    path = write(tmp_path, engine_results(), panels=panels)
    assert rec.read_blueprint(path) == panels
    assert rec.recording_stats(path)["views"] == 2


def test_shared_output_and_input_names_get_distinct_titles() -> None:
    results = {"D": make_result(p=1, m=1, labels={"y": ["speed"], "u": ["speed"]})}
    titles = [title for title, _ in rec.default_panels(FIGURE, results)]
    assert titles == ["speed (output)", "speed (input)", "controller states"]


# --- analytics ----------------------------------------------------------------------------


def test_cli_runs_with_analytics_off(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, {"D": make_result(n=10)})
    monkeypatch.delenv("CI", raising=False)
    monkeypatch.setenv("FORCE_RERUN_ANALYTICS", "1")  # must be overridden by the module
    monkeypatch.setenv("RUST_LOG", "re_analytics=debug")
    env = rec._cli_env()
    assert "CI" in env and "FORCE_RERUN_ANALYTICS" not in env
    proc = rec._run_cli("rrd", "verify", str(path))
    assert proc.returncode == 0
    assert "Analytics disabled" in proc.stderr
    assert "Analytics enabled" not in proc.stderr


# --- bad input ----------------------------------------------------------------------------


def with_(res: SimulationResult, **changes) -> SimulationResult:
    return SimulationResult(**{**res.__dict__, **changes})


def _nan_in_y(res):
    y = res.y.copy()
    y[17, 0] = np.nan
    return with_(res, y=y)


def _inf_in_u_hat(res):
    u_hat = res.u_hat.copy()
    u_hat[3, 1] = -np.inf
    return with_(res, u_hat=u_hat)


def _inf_in_t(res):
    t = res.t.copy()
    t[-1] = np.inf
    return with_(res, t=t)


def _swap_t(res):
    t = res.t.copy()
    t[[10, 11]] = t[[11, 10]]
    return with_(res, t=t)


def _no_samples(res):
    arrays = ("t", "r", "y", "u_c", "u_p", "x_c", "u_act", "u_hat")
    return with_(res, **{name: getattr(res, name)[:0] for name in arrays})


BAD_RESULTS = {
    "nan in y": (_nan_in_y, NonFiniteError, r"y has 1 non-finite sample.*\(17, 0\)"),
    "inf in u_hat": (_inf_in_u_hat, NonFiniteError, r"u_hat .*non-finite.*\(3, 1\)"),
    "inf in t": (_inf_in_t, NonFiniteError, r"t has 1 non-finite"),
    "short u_p": (lambda r: with_(r, u_p=r.u_p[:-1]), AWInputError, "u_p has 999 samples but t"),
    "long x_c": (
        lambda r: with_(r, x_c=np.vstack([r.x_c, r.x_c[:1]])),
        AWInputError,
        "x_c has 1001 samples but t has 1000",
    ),
    "non-monotonic t": (_swap_t, AWInputError, r"t is not monotonic: t\[11\]"),
    "sub-ns time steps": (
        lambda r: with_(r, t=1.0 + np.arange(r.t.size) * 1e-11),
        AWInputError,
        "1 ns time resolution",
    ),
    "empty t": (_no_samples, AWInputError, "t has no samples"),
    "2-D t": (lambda r: with_(r, t=r.t[:, None]), AWInputError, "t must be 1-D"),
    "1-D y": (lambda r: with_(r, y=r.y[:, 0]), AWInputError, r"y must be a 2-D \(N, k\)"),
    "complex u_c": (
        lambda r: with_(r, u_c=r.u_c.astype(complex)),
        AWInputError,
        "u_c must be real numbers",
    ),
    "label count": (
        lambda r: with_(r, labels={"u": ["throttle"]}),
        AWInputError,
        r"labels\['u'\] has 1 names but signal 'u_c' has 2 columns",
    ),
    "repeated label": (
        lambda r: with_(r, labels={"u": ["a", "a"]}),
        AWInputError,
        "repeats a name",
    ),
    "not a SimulationResult": (lambda r: {"t": r.t}, AWInputError, "must be a SimulationResult"),
}


@pytest.mark.parametrize("case", sorted(BAD_RESULTS))
def test_bad_traces_raise_and_write_nothing(tmp_path: Path, case: str) -> None:
    change, error, message = BAD_RESULTS[case]
    results = {"AW": make_result(), "bad": change(make_result())}
    with pytest.raises(error, match=message):
        rec.write_recording(tmp_path / "x.rrd", recording_id="r", figure=FIGURE, results=results)
    assert list(tmp_path.iterdir()) == []


def test_empty_results_raise(tmp_path: Path) -> None:
    with pytest.raises(AWInputError, match="results is empty"):
        rec.write_recording(tmp_path / "x.rrd", recording_id="r", figure=FIGURE, results={})
    with pytest.raises(AWInputError, match="results is empty"):
        rec.default_panels(FIGURE, {})


def test_missing_directory_raises(tmp_path: Path) -> None:
    target = tmp_path / "no" / "such" / "dir" / "x.rrd"
    with pytest.raises(AWInputError, match="does not exist"):
        rec.write_recording(target, recording_id="r", figure=FIGURE, results=engine_results())
    assert not (tmp_path / "no").exists()


def test_directory_as_target_raises(tmp_path: Path) -> None:
    with pytest.raises(AWInputError, match="not a regular file"):
        rec.write_recording(tmp_path, recording_id="r", figure=FIGURE, results=engine_results())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"recording_id": ""}, "recording_id must be a non-empty string"),
        ({"figure": " "}, "figure must be a non-empty string"),
        ({"application_id": None}, "application_id must be a non-empty string"),
        ({"results": {"": make_result(n=5)}}, "design name must be a non-empty string"),
        ({"panels": []}, "panels must be a non-empty sequence"),
        ({"panels": [("title", "/fig5/**")]}, "contents must be a non-empty list"),
        ({"panels": [("", ["/fig5/**"])]}, "title must be a non-empty string"),
    ],
)
def test_bad_arguments_raise(tmp_path: Path, kwargs: dict, message: str) -> None:
    args = {"recording_id": "r", "figure": FIGURE, "results": engine_results(), **kwargs}
    with pytest.raises(AWInputError, match=message):
        rec.write_recording(tmp_path / "x.rrd", **args)
    assert list(tmp_path.iterdir()) == []


def test_verify_rejects_files_that_are_not_recordings(tmp_path: Path) -> None:
    good = write(tmp_path, {"D": make_result()})
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(AWInputError, match="rerun rrd verify failed.*footer"):
        rec.verify_recording(truncated)
    # the CLI exits 0 on files too short to hold a header ("0 files verified"): still an error
    for i, content in enumerate([b"not a recording\n", b"garbage\n", b""]):
        bad = tmp_path / f"bad{i}.rrd"
        bad.write_bytes(content)
        with pytest.raises(AWInputError, match="rerun rrd verify (failed|found no recording)"):
            rec.verify_recording(bad)
    with pytest.raises(AWInputError, match="does not exist"):
        rec.verify_recording(tmp_path / "missing.rrd")


def test_readers_reject_files_that_are_not_recordings(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.rrd"
    garbage.write_bytes(b"not a recording\n")
    for reader in (rec.read_recording, rec.recording_stats, rec.read_blueprint):
        with pytest.raises(AWInputError):
            reader(garbage)
        with pytest.raises(AWInputError, match="does not exist"):
            reader(tmp_path / "missing.rrd")
