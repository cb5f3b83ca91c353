"""Tests of the Python package cprrm (run with pytest after installing it).

The CLI comparisons use the `cprrm` binary named by $CPRRM_BIN, else the
one on PATH; without either they are skipped (the trace is then still
compared with the library's own trace.csv writer, `Result.to_csv`).
"""

import json
import os
import pathlib
import shutil
import subprocess
import threading
import _thread

import numpy as np
import pytest

import cprrm


def cli():
    path = os.environ.get("CPRRM_BIN") or shutil.which("cprrm")
    if not path or not os.path.exists(path):
        pytest.skip("no cprrm binary (set CPRRM_BIN)")
    return path


def short(s):
    """A scenario of the paper, 0.3 s long: the start of the motion, so
    stopping before its end only warns."""
    s = s.copy()
    s.set("simulation.duration_s", 0.3)
    s.set("verdict.stopped_mid_path", "warn")
    return s


def parse_csv(text):
    """trace.csv as a dict of columns: floats parsed exactly, regions as str."""
    lines = text.strip("\n").split("\n")
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    out = {}
    for j, name in enumerate(header):
        col = [r[j] for r in rows]
        out[name] = np.array(col) if name.startswith("region") else np.array([float(v) for v in col])
    return out


def assert_trace_equal(trace, csv_columns):
    assert list(trace) == list(csv_columns)
    for name, expected in csv_columns.items():
        got = trace[name]
        assert got.shape == expected.shape, name
        if name.startswith("region"):
            assert list(got) == list(expected), name
        else:
            # Shortest round-trip text parses back to the very same double.
            assert np.array_equal(got, expected), name


# ---------------------------------------------------------------------------
# Scenario
# ---------------------------------------------------------------------------


def test_presets_toml_round_trip_and_set():
    s = cprrm.Scenario.preset("paper")
    assert s.n_cables == 3
    assert cprrm.Scenario.preset("camera4").n_cables == 4
    s.set("controller.kp", 60)
    s.set("controller.ki", 10.5)
    s.set("model.formulation", "paper")
    s.set("controller.delay", True)
    s.set("trajectory.end_m", [0.4, 0.3, -0.2])
    s.set("controller.kd", np.float64(0.8))
    back = cprrm.Scenario.from_toml(s.to_toml())
    assert back == s
    assert "kp = 60" in s.to_toml()
    with pytest.raises(ValueError, match="not a preset"):
        cprrm.Scenario.preset("nope")


def test_from_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(cprrm.Scenario.preset("paper").to_toml())
    assert cprrm.Scenario.from_file(p) == cprrm.Scenario.preset("paper")
    with pytest.raises(ValueError, match="cannot read scenario"):
        cprrm.Scenario.from_file(tmp_path / "missing.toml")


def test_bad_key_and_bad_type_raise_value_error_and_leave_the_scenario():
    s = cprrm.Scenario.preset("paper")
    before = s.to_toml()
    with pytest.raises(ValueError) as e:
        s.set("controller.kpp", 1)
    assert str(e.value).startswith("controller.kpp is not a scenario key")
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError) as e:
        s.set("controller.kp", "abc")
    assert str(e.value).startswith("controller.kp cannot be set to")
    with pytest.raises(ValueError):
        s.set("controller.kp", "60")  # a string, not a number
    with pytest.raises(TypeError):
        s.set("controller.kp", object())
    assert s.to_toml() == before


def test_error_messages_are_the_clis(tmp_path):
    exe = cli()
    s = cprrm.Scenario.preset("paper")
    for key, value, text in [
        ("controller.kpp", 1, "1"),
        ("controller.kp", "abc", '"abc"'),
    ]:
        with pytest.raises(ValueError) as e:
            s.set(key, value)
        p = subprocess.run(
            [exe, "simulate", "--set", f"{key}={text}", "--out", str(tmp_path / "o"), "--quiet"],
            capture_output=True,
            text=True,
        )
        assert p.returncode != 0
        assert str(e.value) in p.stderr


def test_nan_and_out_of_range_values_fail_at_run_time():
    s = cprrm.Scenario.preset("paper")
    s.set("controller.kp", float("nan"))
    with pytest.raises(ValueError, match="controller.kp must be finite"):
        cprrm.simulate(s)
    s = cprrm.Scenario.preset("paper")
    s.set("carrier.mass_kg", 0)
    with pytest.raises(ValueError, match="carrier.mass_kg"):
        s.validate()


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------


def test_trace_equals_the_clis_trace_csv(tmp_path):
    exe = cli()
    out = tmp_path / "out"
    subprocess.run([exe, "simulate", "--out", str(out), "--quiet", "--no-figures"], check=True)
    r = cprrm.simulate(cprrm.Scenario.preset("paper"))
    text = (out / "trace.csv").read_text()
    assert_trace_equal(r.trace, parse_csv(text))
    assert r.to_csv() == text


def test_trace_columns_units_summary_and_csv_helper():
    r = cprrm.simulate(short(cprrm.Scenario.preset("paper")))
    assert list(r.trace)[:4] == ["t", "x", "y", "z"]
    assert r.trace["t"].dtype == np.float64
    assert len(r.trace["t"]) == 301
    assert r.units["T1"] == "N" and r.units["t"] == "s" and r.units["region3"] == "-"
    assert set(r.units) == set(r.trace)
    assert r.summary["completed"] is True
    assert r.summary["n_cables"] == 3
    assert r.elapsed_s > 0
    assert_trace_equal(r.trace, parse_csv(r.to_csv()))
    assert "run: completed" in r.summary_text()


def test_the_csv_and_figures_follow_the_trace_dict():
    r = cprrm.simulate(short(cprrm.Scenario.preset("paper")))
    assert r.trace["region1"].dtype == np.dtype("<U5")
    assert set(r.trace["region1"]) <= {"con", "smvar"}
    # The arrays are the run's own memory, writable; the CSV is made from them.
    r.trace["x"][0] = 0.125
    assert r.to_csv().splitlines()[1].split(",")[1] == "0.125"
    r.trace["T2"] = r.trace["T2"][:-1]
    with pytest.raises(ValueError, match="column `T2` has 300 values"):
        r.to_csv()
    r.trace["T2"] = np.zeros(301, dtype=np.int64)
    with pytest.raises(ValueError, match="`T2` must stay a 1-D numpy float64 array"):
        r.figures()


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    r = cprrm.simulate(short(cprrm.Scenario.preset("paper")))
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(r.trace)


def test_figures_as_bytes():
    r = cprrm.simulate(short(cprrm.Scenario.preset("paper")))
    svg = r.figures()
    assert "fig03_speed" in svg and len(svg) == 17
    assert b"<svg" in svg["fig03_speed"][:200]
    png = r.figures(format="png")
    assert png["fig05_theta"].startswith(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(ValueError, match="unknown figure format"):
        r.figures("pdf")


def test_a_failed_run_raises_simulation_error_with_the_partial_trace():
    s = cprrm.Scenario.preset("paper")
    # The paper's literal torque map turns singular at t = 4.29 s.
    s.set("model.formulation", "paper")
    with pytest.raises(cprrm.SimulationError, match="singular at t = 4.28") as e:
        cprrm.simulate(s)
    assert isinstance(e.value, RuntimeError)
    assert e.value.summary["completed"] is False
    assert e.value.summary["error"]
    assert len(e.value.trace["t"]) >= 1
    assert e.value.trace["t"][-1] < 6.3


# ---------------------------------------------------------------------------
# Python controllers
# ---------------------------------------------------------------------------


def make_pid(kp=75.5, ki=10.5, kd=0.9, u_max=12.0, h=1e-3):
    """The Rust sampled-data PID, written in Python: u = kp e + ki z + kd edot
    clamped to +-u_max; z += h e after each instant unless clamped in the
    direction of e."""
    state = {"z": None}

    def pid(t, measured, reference):
        e = reference["theta"] - measured["theta"]
        edot = reference["thetadot"] - measured["thetadot"]
        z = state["z"] if state["z"] is not None else np.zeros_like(e)
        v = kp * e + ki * z + kd * edot
        clamped = np.abs(v) > u_max
        state["z"] = z + np.where(clamped & (e * v > 0), 0.0, h * e)
        return np.clip(v, -u_max, u_max)

    return pid


def test_python_pid_reproduces_the_rust_sampled_pid():
    s = cprrm.Scenario.preset("paper")
    s.set("controller.kind", "pid")
    s.set("controller.period_s", 0.001)
    rust = cprrm.simulate(s)
    py = cprrm.simulate(s, controller=make_pid())
    assert py.controller_calls > 6000
    for k in ["x", "y", "z"]:
        assert np.max(np.abs(rust.trace[k] - py.trace[k])) <= 1e-9, k
    assert np.max(np.abs(rust.trace["u1"] - py.trace["u1"])) <= 1e-6


def test_the_controller_sees_the_reference_and_measurement():
    s = short(cprrm.Scenario.preset("paper"))
    s.set("controller.period_s", 0.01)
    seen = []
    pid = make_pid(h=0.01)

    def f(t, measured, reference):
        shape = lambda v: v.shape if hasattr(v, "shape") else type(v).__name__
        seen.append((t, {k: shape(v) for k, v in measured.items()}, {k: v.shape for k, v in reference.items()}))
        return pid(t, measured, reference)

    cprrm.simulate(s, controller=f)
    t, m, r = seen[1]
    assert abs(t - 0.01) < 1e-12
    # The measurement and what the controller can estimate from it.
    assert m == {
        "theta": (3,),
        "thetadot": (3,),
        "p": (3,),
        "pdot": (3,),
        "structure_matrix": (3, 3),
        "distribute": "Distribute",
    }
    assert r == {"p": (3,), "pdot": (3,), "pddot": (3,), "theta": (3,), "thetadot": (3,), "thetaddot": (3,)}


def test_a_controller_needs_a_period():
    with pytest.raises(ValueError, match="controller.period_s"):
        cprrm.simulate(cprrm.Scenario.preset("paper"), controller=make_pid())


def test_a_controller_that_raises_stops_the_run_with_its_exception():
    s = cprrm.Scenario.preset("paper")
    s.set("controller.period_s", 0.001)
    calls = []

    def f(t, measured, reference):
        calls.append(t)
        if len(calls) == 50:
            raise ZeroDivisionError("boom in my controller")
        return [0.0, 0.0, 0.0]

    with pytest.raises(ZeroDivisionError, match="boom in my controller") as e:
        cprrm.simulate(s, controller=f)
    # The traceback reaches into the controller.
    assert any(fr.name == "f" for fr in e.traceback)
    # The run stopped at once: no call after the failing one.
    assert len(calls) == 50


def test_a_controller_of_the_wrong_length_raises_value_error():
    s = short(cprrm.Scenario.preset("paper"))
    s.set("controller.period_s", 0.001)
    with pytest.raises(ValueError, match="returned 2 voltages, expected 3"):
        cprrm.simulate(s, controller=lambda t, m, r: [1.0, 2.0])
    with pytest.raises(ValueError, match="must return 3 voltages"):
        cprrm.simulate(s, controller=lambda t, m, r: "abc")


def test_keyboard_interrupt_from_the_controller():
    s = cprrm.Scenario.preset("paper")
    s.set("controller.period_s", 0.001)
    n = {"calls": 0}

    def f(t, measured, reference):
        n["calls"] += 1
        if n["calls"] == 10:
            raise KeyboardInterrupt
        return [0.0, 0.0, 0.0]

    with pytest.raises(KeyboardInterrupt):
        cprrm.simulate(s, controller=f)
    assert n["calls"] == 10


def test_ctrl_c_during_a_long_run_raises_keyboard_interrupt():
    s = cprrm.Scenario.preset("paper")
    # About 4 s of work in Rust (a coarse trace keeps the memory small), so
    # that the interrupt comes during the run.
    s.set("simulation.duration_s", 600)
    s.set("simulation.output_interval_s", 0.01)
    timer = threading.Timer(0.2, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            cprrm.simulate(s)
    finally:
        timer.cancel()
    # The interpreter survives and runs again.
    assert cprrm.simulate(short(cprrm.Scenario.preset("paper"))).summary["completed"]


# ---------------------------------------------------------------------------
# sweep, workspace, pose
# ---------------------------------------------------------------------------


def test_sweep_matches_single_runs():
    s = short(cprrm.Scenario.preset("paper"))
    res = cprrm.sweep(s, vary={"controller.kp": [40, 60], "controller.kd": [0.5, 0.9]}, threads=2)
    assert res["index"] == [0, 1, 2, 3]
    assert res["controller.kp"] == [40, 40, 60, 60]
    assert res["controller.kd"] == [0.5, 0.9, 0.5, 0.9]
    assert all(res["completed"])
    one = s.copy()
    one.set("controller.kp", 60)
    one.set("controller.kd", 0.5)
    r = cprrm.simulate(one)
    assert abs(res["max_position_error_m"][2] - r.summary["max_position_error_m"]) < 1e-12


def test_sweep_errors():
    s = short(cprrm.Scenario.preset("paper"))
    with pytest.raises(ValueError, match="controller.kpp"):
        cprrm.sweep(s, vary={"controller.kpp": [1]})
    res = cprrm.sweep(s, vary={"controller.kp": [-1, 50]})
    assert res["completed"] == [False, True]
    assert res["error"][0] == "controller.kp must be > 0, got -1"
    assert np.isnan(res["max_position_error_m"][0])


def test_workspace_volume():
    w = cprrm.workspace(cprrm.Scenario.preset("paper"), n=8)
    assert 0 < w["volume_m3"] < w["box_volume_m3"]
    assert w["method"] == "unique" and w["cells"] == 512
    w4 = cprrm.workspace(cprrm.Scenario.preset("camera4"), n=6)
    assert w4["method"] == "optimal"
    with pytest.raises(ValueError):
        cprrm.workspace(cprrm.Scenario.preset("camera4"), n=6, method="unique")


def test_pose_statics():
    s = cprrm.Scenario.preset("paper")
    d = cprrm.pose(s, position=[0.3, 0.25, -0.4])
    a = d["structure_matrix"]
    assert a.shape == (3, 3)
    t = d["tensions_n"]
    assert d["residual"] < 1e-9
    assert d["feasible"] == bool(np.all(t >= 0))
    assert d["lengths_m"].shape == (3,)
    assert d["winch_angles_rad"] is None or d["winch_angles_rad"].shape == (3,)
    # sum T_i u_i holds the carrier up: a vertical force.
    f = a.T @ t
    assert abs(f[0]) < 1e-9 and abs(f[1]) < 1e-9 and f[2] > 0
    with pytest.raises(ValueError, match="not inside"):
        cprrm.pose(s, position=[5.0, 0.0, -0.1])


def test_optimize_improves_on_the_start_and_never_reports_an_infeasible_best():
    s = short(cprrm.Scenario.preset("paper"))
    res = cprrm.optimize(
        s,
        vary=["controller.kp=20:300", "controller.kd=0.1:3"],
        minimize="max_position_error_m",
        constraints=["max_abs_voltage_v<=3"],
        verdict="warnings",
        budget=10,
        population=4,
        threads=2,
    )
    h = res["history"]
    assert len(h["index"]) == 10 and h["index"][0] == 0
    b = res["best"]
    assert b is not None and h["feasible"][b]
    assert h["max_abs_voltage_v"][b] <= 3
    feasible = [i for i in h["index"] if h["feasible"][i]]
    assert h["objective"][b] == min(h["objective"][i] for i in feasible)
    r = cprrm.simulate(res["best_scenario"])
    assert r.summary["max_position_error_m"] == h["max_position_error_m"][b]
    with pytest.raises(ValueError, match="controller.kpp"):
        cprrm.optimize(s, vary=["controller.kpp=1:2"], minimize="max_position_error_m")


def test_dask_sweep_and_optimize_match_the_local_runs():
    distributed = pytest.importorskip("distributed")
    s = short(cprrm.Scenario.preset("paper"))
    vary = {"controller.kp": [40, 60, 80], "controller.kd": [0.5, 0.9]}
    local = cprrm.sweep(s, vary=vary, threads=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        with distributed.Client(cluster) as client:
            remote = cprrm.sweep(s, vary=vary, client=client)
            args = dict(
                vary=["controller.kp=20:300"],
                minimize="max_position_error_m",
                verdict="warnings",
                budget=7,
                population=3,
            )
            opt_remote = cprrm.optimize(s, client=client, **args)
    assert remote.keys() == local.keys()
    for k in local:
        if isinstance(local[k], np.ndarray):
            np.testing.assert_array_equal(remote[k], local[k])
        else:
            assert remote[k] == local[k], k
    opt_local = cprrm.optimize(s, threads=2, **args)
    for k, v in opt_local["history"].items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(opt_remote["history"][k], v)
        else:
            assert opt_remote["history"][k] == v, k
    assert opt_remote["best"] == opt_local["best"]


def test_sweep_csv_is_a_plain_csv_that_pandas_reads_without_options(tmp_path):
    """sweep.csv has its header on the first line; the identity is in the
    sidecar sweep.json."""
    pd = pytest.importorskip("pandas")
    exe = cli()
    scenario = tmp_path / "short.toml"
    scenario.write_text(
        '[[winch]]\n[[winch]]\n[[winch]]\n[simulation]\nduration_s = 0.3\n'
        '[verdict]\nstopped_mid_path = "warn"\n'
    )
    out = tmp_path / "sw"
    subprocess.run(
        [exe, "sweep", "-q", "--scenario", str(scenario), "--out", str(out),
         "--vary", "controller.kp=40,80"],
        check=True,
    )
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["index"]) == [0, 1]
    assert list(table["controller.kp"]) == [40, 80]
    assert set(table["verdict"]) <= {"ok", "warnings"}
    assert (table["max_position_error_m"] > 0).all()


    side = json.loads((out / "sweep.json").read_text())
    assert side["format"] == "cprrm sweep" and side["runs"] == 2


def short_platform():
    """ipanema1 (8 cables, 6-DOF), its first 0.5 s."""
    s = cprrm.Scenario.preset("ipanema1")
    s.set("simulation.duration_s", 0.5)
    s.set("verdict.stopped_mid_path", "ignore")
    return s


def test_a_6dof_platform_runs_through_simulate_and_sweep():
    r = cprrm.simulate(short_platform())
    t = r.trace
    for name in ("a", "b", "c", "a_ref", "wx", "wz_ref", "T8", "theta8"):
        assert name in t, name
    assert r.units["a"] == "rad" and r.units["wx"] == "rad/s"
    # Started in equilibrium and held within 10-720 N with the feedforward.
    assert r.summary["verdict"] == "ok", r.summary["verdict_reasons"]
    assert r.summary["max_orientation_error_rad"] < 1e-3
    assert min(t["T1"].min(), t["T8"].min()) >= 10.0
    cols = cprrm.sweep(short_platform(), vary={"controller.kind": ["pid", "pid-feedforward"]})
    assert list(cols["verdict"]) == ["ok", "ok"]
    # The PID alone lags; the feedforward does not.
    err = cols["max_position_error_m"]
    assert err[1] < err[0]
    assert err[1] == r.summary["max_position_error_m"]


ROBOCRANE6 = os.path.join(
    os.path.dirname(__file__), "..", "..", "cprrm-scenario", "tests", "fixtures", "robocrane6.toml"
)


def test_a_6_cable_platform_runs_through_simulate_sweep_pose_and_workspace():
    """n = k = 6: the tensions are unique (a square structure matrix)."""
    s = cprrm.Scenario.from_file(ROBOCRANE6)
    s.set("simulation.duration_s", 0.5)
    s.set("verdict.stopped_mid_path", "ignore")
    for cable in ("rigid", "elastic"):
        c = s.copy()
        c.set("model.cable", cable)
        r = cprrm.simulate(c)
        assert r.summary["n_cables"] == 6
        assert r.summary["verdict"] == "ok", (cable, r.summary["verdict_reasons"])
        assert "T6" in r.trace and "T7" not in r.trace
        assert min(r.trace["T%d" % (i + 1)].min() for i in range(6)) >= 10.0
    cols = cprrm.sweep(s, vary={"controller.kp": [40.0, 80.0]})
    assert list(cols["completed"]) == [True, True]
    p = cprrm.pose(s, position=[0.0, 0.0, 1.0])
    a = np.asarray(p["structure_matrix"])
    assert a.shape == (6, 6)
    # Unique tensions: A^T T = m g e_z holds exactly and T = A^-T (m g e_z).
    t = np.asarray(p["tensions_n"])
    np.testing.assert_allclose(a.T @ t, [0, 0, 25.0 * 9.81, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(t, np.linalg.solve(a.T, [0, 0, 25.0 * 9.81, 0, 0, 0]), rtol=1e-9)
    v = cprrm.workspace(s, n=4)
    assert 0.0 < v["fraction"] <= 1.0


def test_a_tension_aware_python_controller_tracks_camera4():
    """The example of docs/python.md: a task-space PD through
    measured["distribute"], no kinematics of its own."""
    s = cprrm.Scenario.preset("camera4")
    s.set("controller.period_s", 0.001)
    m, g = 0.5, 9.81
    r_m, k_t, k_e, r0 = 1.55, 0.0191, 0.0191, 0.0164
    seen = {}

    def task_pd(t, measured, reference):
        if not seen:
            seen.update(measured)
        e = reference["p"] - measured["p"]
        edot = reference["pdot"] - measured["pdot"]
        w = m * (reference["pddot"] + 2500.0 * e + 100.0 * edot + np.array([0.0, 0.0, g]))
        tension = measured["distribute"](w)
        return r_m * r0 * tension / k_t + k_e * reference["thetadot"]

    r = cprrm.simulate(s, controller=task_pd)
    # The estimate at the start is the reference's first point (the run
    # starts there at rest), the structure matrix's rows are unit vectors.
    np.testing.assert_allclose(seen["p"], [0.2, 0.15, -0.35], atol=1e-9)
    a = np.asarray(seen["structure_matrix"])
    assert a.shape == (4, 3)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-12)
    assert "orientation" not in seen
    # distribute(w) gives S^T T = w for a feasible wrench, and refuses a
    # wrench no positive tensions can hold (pushing the carrier up).
    w = np.array([0.0, 0.0, m * g])
    t = seen["distribute"](w)
    np.testing.assert_allclose(a.T @ t, w, atol=1e-9)
    with pytest.raises(ValueError, match="not feasible"):
        seen["distribute"]([0.0, 0.0, -10.0])
    with pytest.raises(ValueError, match="3 finite values"):
        seen["distribute"]([0.0, 0.0])
    assert r.summary["completed"]
    # 1.0 mm with these gains (6.3 mm at 400 and 40).
    assert r.summary["max_position_error_m"] < 1.5e-3, r.summary["max_position_error_m"]
    assert r.summary["verdict"] == "ok", r.summary["verdict_reasons"]
    assert r.summary["min_tension_n"] and min(r.summary["min_tension_n"]) > 0.0


def test_a_platform_controller_sees_orientation_and_a_6_column_structure_matrix():
    s = cprrm.Scenario.preset("ipanema1")
    s.set("controller.period_s", 0.001)
    s.set("simulation.duration_s", 0.01)
    s.set("verdict.stopped_mid_path", "ignore")
    seen = {}

    def hold(t, measured, reference):
        if not seen:
            seen.update(measured)
        return np.zeros(8)

    cprrm.simulate(s, controller=hold)
    a = np.asarray(seen["structure_matrix"])
    assert a.shape == (8, 6)
    np.testing.assert_allclose(seen["orientation"], [0.0, 0.0, 0.0], atol=1e-9)
    assert seen["omega"].shape == (3,)
    # The weight of the 25 kg platform, shared out within 10-720 N.
    w = np.array([0.0, 0.0, 25.0 * 9.81, 0.0, 0.0, 0.0])
    t = seen["distribute"](w)
    np.testing.assert_allclose(a.T @ t, w, atol=1e-6)
    assert t.min() >= 10.0 - 1e-9 and t.max() <= 720.0 + 1e-9


def test_pose_of_a_platform_takes_orientation_wrench_and_limits():
    s = cprrm.Scenario.preset("ipanema1")
    p = cprrm.pose(s, position=[0.0, 0.0, 1.0])
    a = np.asarray(p["structure_matrix"])
    assert a.shape == (8, 6)
    # The tensions hold the 25 kg platform (g = 9.81 m/s^2 in the preset):
    # A^T T = m g e_z, no moment, and the wrench given back is gravity's.
    w = a.T @ np.asarray(p["tensions_n"])
    np.testing.assert_allclose(w, [0, 0, 25.0 * 9.81, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(w, -np.asarray(p["wrench"]), atol=1e-6)
    turned = cprrm.pose(s, position=[0.0, 0.0, 1.0], orientation=[0.0, 0.0, 0.2])
    assert not np.allclose(turned["lengths_m"], p["lengths_m"])
    pushed = cprrm.pose(s, position=[0.0, 0.0, 1.0], wrench=[10.0, 0, 0, 0, 0, 0])
    w = np.asarray(pushed["structure_matrix"]).T @ np.asarray(pushed["tensions_n"])
    # The wrench replaces gravity's, as `cprrm pose --wrench`: A^T T = -w.
    np.testing.assert_allclose(w, [-10.0, 0, 0, 0, 0, 0], atol=1e-6)
    tight = cprrm.pose(s, position=[0.0, 0.0, 1.0], tension_limits=(1.0, 10.0))
    assert tight["feasible"] is False
    with pytest.raises(ValueError, match="wrench has 3 values"):
        cprrm.pose(s, position=[0.0, 0.0, 1.0], wrench=[1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="orientation needs a 6-DOF"):
        cprrm.pose(cprrm.Scenario.preset("camera4"), position=[0.2, 0.15, -0.3], orientation=[0, 0, 0])


def test_workspace_of_a_platform_is_a_share_of_its_box():
    v = cprrm.workspace(cprrm.Scenario.preset("ipanema1"), n=4)
    assert 0.0 < v["fraction"] <= 1.0
    assert v["tension_limits_n"][0] == [10.0, 720.0]


# ---------------------------------------------------------------------------
# Workspace metrics on a grid, robot files
# ---------------------------------------------------------------------------

FIXTURES = pathlib.Path(__file__).resolve().parents[2] / "cprrm-scenario" / "tests" / "fixtures" / "import"


def test_workspace_metrics_per_grid_point_are_the_clis_grid_csv(tmp_path):
    s = cprrm.Scenario.preset("paper")
    w = cprrm.workspace(s, n=6, metric=["capacity-margin", "condition-number"], resolution=(5, 4, 3))
    g = w["grid"]
    assert w["metrics"] == ["capacity_margin", "condition_number"]
    assert set(g) == {"x", "y", "z", "feasible", "capacity_margin", "condition_number"}
    assert all(g[k].shape == (60,) for k in g)
    # x fastest, then y, then z: the rows of grid.csv.
    assert len(np.unique(g["x"][:5])) == 5 and np.all(g["y"][:5] == g["y"][0])
    assert np.all(g["z"][:20] == g["z"][0]) and g["z"][20] > g["z"][0]
    # Three cables, one distribution: feasible exactly where the gravity
    # wrench lies in the available wrench set, i.e. the margin is >= 0.
    m = g["capacity_margin"]
    assert g["feasible"].dtype == bool and g["feasible"].any() and not g["feasible"].all()
    assert np.all(m[g["feasible"]] >= -1e-9) and np.all(m[~g["feasible"]] < 1e-9)
    # One point against `pose`.
    k = int(np.argmax(g["feasible"]))
    p = cprrm.pose(s, position=[g["x"][k], g["y"][k], g["z"][k]])
    assert p["feasible"]
    # The CLI's grid.csv, value for value.
    out = tmp_path / "ws"
    subprocess.run(
        [cli(), "workspace", "--resolution", "5,4,3", "--volume-resolution", "6", "--metric",
         "capacity-margin,condition-number", "--quiet", "--out", str(out)],
        check=True,
    )
    lines = (out / "grid.csv").read_text().strip().split("\n")
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    col = lambda name: [r[header.index(name)] for r in rows]  # noqa: E731
    num = lambda cells: np.array([float(c) if c else np.nan for c in cells])  # noqa: E731
    for name in ("x", "y", "z", "capacity_margin", "condition_number"):
        np.testing.assert_array_equal(g[name], num(col(name)), err_msg=name)
    assert list(g["feasible"]) == [c == "true" for c in col("feasible")]
    assert w["volume_m3"] == pytest.approx(json.loads((out / "workspace.json").read_text())["volume_m3"], rel=1e-12)


def test_workspace_metrics_of_a_platform_and_bad_metric_arguments():
    s = cprrm.Scenario.preset("ipanema1")
    w = cprrm.workspace(s, n=3, metric="all", resolution=3, method="closed-form")
    assert "stiffness_rotational_nm_per_rad" in w["metrics"] and len(w["metrics"]) == 5
    g = w["grid"]
    assert g["x"].shape == (27,)
    # The centre of ipanema1's frame holds the platform: a feasible point
    # with a positive translational stiffness.
    c = 13
    assert g["feasible"][c] and g["stiffness_translational_n_per_m"][c] > 0
    assert "grid" not in cprrm.workspace(s, n=3, method="closed-form")
    paper = cprrm.Scenario.preset("paper")
    with pytest.raises(ValueError, match="stiffness-rotational"):
        cprrm.workspace(paper, n=4, metric="stiffness-rotational")
    with pytest.raises(ValueError, match="metric"):
        cprrm.workspace(paper, n=4, metric="bogus")
    with pytest.raises(ValueError, match="resolution"):
        cprrm.workspace(paper, n=4, metric="tension-factor", resolution=1)
    with pytest.raises(TypeError, match="resolution"):
        cprrm.workspace(paper, n=4, metric="tension-factor", resolution="big")


def test_import_robot_in_both_formats_gives_the_hand_written_statics():
    hand = cprrm.Scenario.from_file(str(FIXTURES / "rig8.toml"))
    w = cprrm.import_robot(str(FIXTURES / "rig8.wcrfx"))
    assert w["pattern"] == "3R3T" and w["n_cables"] == 8
    assert len(w["unmapped"]) == 17
    assert any(u.startswith('models/robot/platform@swing_angle = "45.000000"') for u in w["unmapped"])
    assert w["notes"] and w["toml"].startswith("# cprrm scenario")
    # The CASPR model from its bodies file (the cables file found beside
    # it) and from its cables file give the same TOML.
    c = cprrm.import_robot(str(FIXTURES / "rig8_bodies.xml"))
    assert c["toml"] == cprrm.import_robot(str(FIXTURES / "rig8_cables.xml"))["toml"]
    for d in (w, c):
        s = cprrm.Scenario.from_toml(d["toml"])
        for pos, ori in (([0, 0, 0.9], [0, 0, 0]), ([0.4, -0.3, 1.2], [0.05, -0.1, 0.2])):
            a = cprrm.pose(s, position=pos, orientation=ori)
            b = cprrm.pose(hand, position=pos, orientation=ori)
            np.testing.assert_allclose(a["lengths_m"], b["lengths_m"], rtol=0, atol=1e-9)
            np.testing.assert_allclose(a["structure_matrix"], b["structure_matrix"], rtol=0, atol=1e-9)
    assert cprrm.import_robot(str(FIXTURES / "rig8.wcrfx"), name="mine")["name"] == "mine"


def test_import_robot_refuses_bad_files_in_one_line(tmp_path):
    foreign = tmp_path / "foreign.xml"
    foreign.write_text('<?xml version="1.0"?>\n<project/>\n')
    with pytest.raises(ValueError, match="foreign.xml:2:1: <project>: is not a robot file"):
        cprrm.import_robot(str(foreign))
    with pytest.raises(OSError, match="cannot read"):
        cprrm.import_robot(str(tmp_path / "missing.wcrfx"))
    with pytest.raises(ValueError, match="WireX robot file"):
        cprrm.import_robot(str(FIXTURES / "rig8.wcrfx"), cables=str(FIXTURES / "rig8_cables.xml"))
    lone = tmp_path / "lone_bodies.xml"
    lone.write_text((FIXTURES / "rig8_bodies.xml").read_text())
    with pytest.raises(ValueError, match="cables=PATH"):
        cprrm.import_robot(str(lone))


MIDS = [(0.3, 0.0), (0.6, 0.25), (0.3, 0.5), (0.0, 0.25), (0.15, 0.0), (0.45, 0.5), (0.6, 0.125), (0.0, 0.375)]


@pytest.mark.parametrize("n", [5, 8, 12])
def test_point_masses_of_5_to_12_cables_run_through_simulate_sweep_and_workspace(n):
    """camera4 with n - 4 more cables from the top edges of its box."""
    text = cprrm.Scenario.preset("camera4").to_toml()
    for x, y in MIDS[: n - 4]:
        text += "\n[[cable]]\nanchor_m = [%r, %r, 0.0]\ninitial_wound_m = 0.40\n" % (x, y)
    s = cprrm.Scenario.from_toml(text)
    s.set("simulation.duration_s", 1.0)
    s.set("verdict.stopped_mid_path", "ignore")
    assert s.n_cables == n
    for cable in ("rigid", "elastic"):
        c = s.copy()
        c.set("model.cable", cable)
        r = cprrm.simulate(c)
        assert r.summary["completed"], (n, cable)
        assert "T%d" % n in r.trace and "T%d" % (n + 1) not in r.trace
        assert r.summary["max_position_error_m"] < 0.01, (n, cable, r.summary["max_position_error_m"])
    cols = cprrm.sweep(s, vary={"controller.kp": [60.0, 80.0]})
    assert list(cols["completed"]) == [True, True]
    v = cprrm.workspace(s, n=4)
    assert 0.0 < v["fraction"] <= 1.0


def test_a_12_cable_platform_runs_through_simulate_sweep_and_workspace():
    text = cprrm.Scenario.preset("ipanema1").to_toml()
    for a, b in [
        ((0.0, 1.5, 2.0), (0.0, 0.06, 0.0)),
        ((2.0, 0.0, 2.0), (0.06, 0.0, 0.0)),
        ((0.0, -1.5, 2.0), (0.0, -0.06, 0.0)),
        ((-2.0, 0.0, 2.0), (-0.06, 0.0, 0.0)),
    ]:
        text += "\n[[cable]]\nanchor_m = [%r, %r, %r]\nattachment_m = [%r, %r, %r]\ninitial_wound_m = 4.0\n" % (a + b)
    s = cprrm.Scenario.from_toml(text)
    s.set("simulation.duration_s", 0.5)
    s.set("verdict.stopped_mid_path", "ignore")
    assert s.n_cables == 12
    for cable in ("rigid", "elastic"):
        c = s.copy()
        c.set("model.cable", cable)
        r = cprrm.simulate(c)
        assert r.summary["verdict"] == "ok", (cable, r.summary["verdict_reasons"])
        assert "T12" in r.trace
    cols = cprrm.sweep(s, vary={"controller.kp": [40.0, 80.0]})
    assert list(cols["completed"]) == [True, True]
    v = cprrm.workspace(s, n=4)
    assert 0.0 < v["fraction"] <= 1.0
