"""The Python package against the CLI (same numbers), python-control (same poles, zeros and step
info from the exported matrices) and bad input (exceptions with the library's messages)."""

import json
import tomllib

import numpy as np
import pytest

import tiptoe

POLES, ZEROS = "-1/Tc,-20,-20,-20", "-20,-20"


def cli_json(cli, *args):
    return json.loads(cli(*args).stdout)


# ---------------------------------------------------------------------------------------------
# The same numbers as the CLI
# ---------------------------------------------------------------------------------------------


def test_flywheel_balance_model_and_gains_equal_the_clis(cli):
    m = tiptoe.load_model("models/flywheel.toml")
    ins = tiptoe.inspect(m)
    c = cli_json(cli, "inspect", "models/flywheel.toml", "--json")
    for k in ("Y1", "Y2", "Tc", "Gv", "D", "angular_velocity_gain"):
        assert ins[k] == c[k], k  # the same code and a lossless JSON round trip: bit for bit
    np.testing.assert_array_equal(ins["H"], np.array(c["H"]))
    np.testing.assert_array_equal(ins["C"], np.array(c["C"]))
    # the paper's §5 values
    assert ins["Y1"] == pytest.approx(4.0, abs=1e-12)
    assert ins["Tc"] == pytest.approx(0.319275, abs=5e-7)
    d = tiptoe.design(m, POLES, ZEROS)
    cd = cli_json(cli, "design", "models/flywheel.toml", f"--poles={POLES}", f"--zeros={ZEROS}", "--json")
    for k in ("kdd", "kd", "kL", "kq", "alpha1", "alpha2", "Y1", "Y2", "Tc", "dc_gain", "ramp_delay"):
        assert d[k] == cd[k], k
    np.testing.assert_array_equal(d["tf"]["num"], cd["tf"]["num"])
    np.testing.assert_array_equal(d["state_space"]["closed_loop"]["A"], cd["state_space"]["closed_loop"]["A"])
    assert d["step_info"] == cd["step_info"]
    assert d["alpha1"] == pytest.approx(0.1) and d["alpha2"] == pytest.approx(0.0025)


def test_a_model_from_a_dict_is_the_model_from_its_file(root):
    with open(root / "models" / "flywheel.toml", "rb") as f:
        as_dict = tomllib.load(f)
    a = tiptoe.inspect(as_dict)
    b = tiptoe.inspect("models/flywheel.toml")
    np.testing.assert_array_equal(a["H"], b["H"])
    assert a["Tc"] == b["Tc"]


def test_fig05_delays_equal_the_clis(cli, tmp_path):
    out = tmp_path / "fig05"
    cli("run", "scenarios/fig05-tracking.toml", "--out", str(out))
    cli_metrics = json.loads((out / "metrics.json").read_text())
    run = tiptoe.simulate("scenarios/fig05-tracking.toml")
    assert run.outcome == cli_metrics["variants"][0]["outcome"]
    delays = [c for c in run.claims() if c["quantity"].startswith("delay")]
    assert len(delays) >= 3, run.claims()
    theirs = {c["quantity"]: c["ours"] for c in cli_metrics["paper"]}
    for c in delays:
        assert c["ours"] == theirs[c["quantity"]], c["quantity"]
        # the claims state the delay in ms (the paper's unit): ≈ 50 ms
        assert c["unit"] == "ms", c
        assert c["ours"] == pytest.approx(50.0, abs=2.0)
    # the trajectory is the CLI's CSV, column for column
    import pandas as pd

    csv = pd.read_csv(out / "trajectory.csv")
    assert list(run.trajectory.columns) == list(csv.columns)
    np.testing.assert_array_equal(run.trajectory["q2"].to_numpy(), csv["q2"].to_numpy())
    units = {c["name"]: c["unit"] for c in run.columns}
    assert units["q2"] == "rad" and units["tau2"] == "N·m" and units["t"] == "s"


def test_simulate_from_a_dict_and_as_a_record_array(root):
    with open(root / "scenarios" / "fig05-tracking.toml", "rb") as f:
        spec = tomllib.load(f)
    spec["time"]["end"] = 1.0  # a short run
    run = tiptoe.simulate(spec, base_dir=root / "scenarios", as_frame=False)
    tr = run.trajectory
    assert isinstance(tr, np.recarray)
    assert tr["t"][-1] == pytest.approx(1.0)
    assert run.outcome == {"outcome": "completed"}


# ---------------------------------------------------------------------------------------------
# Sweeps: each row is the single run of its settings
# ---------------------------------------------------------------------------------------------

FIG10 = "scenarios/fig10-fig11-servo-noise-saturation.toml"


def fig10_single(root, rate, seed, end):
    """Fig 10's first variant ("q2 fast") as a dict, with one servo rate and noise seed."""
    with open(root / FIG10, "rb") as f:
        spec = tomllib.load(f)
    for k in ("variant", "paper", "plot", "inferred"):
        spec.pop(k, None)
    spec["time"]["end"] = end
    spec["servo"]["rate"] = rate
    spec["sensors"]["seed"] = seed
    return spec


def test_sweep_rows_are_the_single_runs_of_their_settings(root):
    # Fig 10 through the fast ramp: two servo rates × two noise seeds, on two threads
    end = 1.5
    sw = tiptoe.sweep(FIG10, vary={"servo.rate": [100, 250]}, seeds=2, set=[f"time.end={end}"], threads=2)
    runs = sw.runs
    assert list(runs["run"]) == [0, 1, 2, 3]
    assert list(runs["servo.rate"]) == [100, 100, 250, 250]
    assert list(runs["sensors.seed"]) == [2017, 2018, 2017, 2018]
    assert sw.stayed_up["runs"] == 4
    names = [m["name"] for m in sw.metrics]
    for k in ("peak_abs_tau2", "peak_abs_q1", "rms_error_y2"):
        assert k in names and k in runs.columns
    for _, row in runs.iterrows():
        one = tiptoe.simulate(
            fig10_single(root, int(row["servo.rate"]), int(row["sensors.seed"]), end),
            base_dir=root / "scenarios",
        )
        tr = one.trajectory
        assert row["outcome"] == one.outcome["outcome"]
        assert row["stayed_up"] == (one.outcome["outcome"] == "completed")
        # the same code on the same trajectory: a largest |x| is exact; a mean of squares is summed
        # in another order by numpy (a few units in the last place)
        assert row["peak_abs_tau2"] == np.abs(tr["tau2"]).max()
        assert row["peak_abs_q1"] == np.abs(tr["q1"]).max()
        err = tr["y2"] - tr["y2c"]
        assert row["rms_error_y2"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-12)
    # and the settings matter: each seed and each rate gives other numbers
    tau = runs["peak_abs_tau2"].to_numpy()
    assert len(set(tau)) == 4, tau
    assert sw.summary["stayed_up"]["stayed_up"] == int(runs["stayed_up"].sum())


def test_sweep_from_a_dict_into_a_directory_is_the_clis_table(root, tmp_path):
    spec = {
        "scenario": FIG10,
        "vary": ["servo.delay=0:0.01:3"],
        "set": ["time.end=1.5"],
    }
    out = tmp_path / "sweep"
    sw = tiptoe.sweep(spec, base_dir=root, out=out, threads=1)
    mem = tiptoe.sweep(FIG10, vary=["servo.delay=0:0.01:3"], set={"time.end": 1.5}, as_frame=False)
    assert isinstance(mem.runs, np.recarray)
    assert sw.hash == mem.hash
    import pandas as pd

    csv = pd.read_csv(out / "runs.csv")
    assert list(sw.runs.columns) == list(csv.columns)
    def cells(v):  # pandas reads an empty text field as NaN; ours is None
        return [None if isinstance(x, float) and np.isnan(x) else x for x in v]

    for c in csv.columns:
        if sw.runs[c].dtype.kind == "f":
            # runs.csv writes the shortest form that reads back to the same f64
            np.testing.assert_array_equal(sw.runs[c].to_numpy(), csv[c].to_numpy())
            np.testing.assert_array_equal(mem.runs[c], csv[c].to_numpy())
        else:
            assert cells(sw.runs[c]) == cells(csv[c]) == cells(mem.runs[c]), c
    assert list(sw.runs["servo.delay"]) == [0.0, 0.005, 0.01]


def test_sweep_bad_input_raises_with_the_clis_message(cli):
    with pytest.raises(tiptoe.TiptoeError) as e:
        tiptoe.sweep(FIG10, vary=["servo.rate=-5"])
    p = cli("sweep", FIG10, "--vary=servo.rate=-5", "--out", "/nonexistent/never", check=False)
    assert p.returncode != 0 and str(e.value) in p.stderr, (str(e.value), p.stderr)
    assert "servo.rate" in str(e.value)
    with pytest.raises(tiptoe.TiptoeError, match="samples"):
        tiptoe.sweep(FIG10, samples=3)  # 3 samples of nothing random
    with pytest.raises(tiptoe.TiptoeError, match="--seeds sets sensors.seed already"):
        tiptoe.sweep(FIG10, vary=["sensors.seed=1,2"], seeds=2)
    with pytest.raises(tiptoe.TiptoeError, match="unknown field `vray`"):
        tiptoe.sweep({"scenario": FIG10, "vray": []})
    with pytest.raises(tiptoe.TiptoeError, match="no-such-scenario"):
        tiptoe.sweep("no-such-scenario.toml")


# ---------------------------------------------------------------------------------------------
# python-control from the exported matrices and transfer functions
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "poles,zeros,filtered",
    [(POLES, ZEROS, True), ("-1/Tc,-8+6i,-15", "", False), ("-5,-6,-7+7i", "-10", True)],
)
def test_python_control_finds_the_same_poles_zeros_and_step_info(poles, zeros, filtered):
    ct = pytest.importorskip("control")
    d = tiptoe.design("models/flywheel.toml", poles, zeros, filtered=filtered)
    cl = d["state_space"]["closed_loop"]
    sys_cl = ct.ss(cl["A"], cl["B"], cl["C"], cl["D"])
    # poles: eigenvalues of Eq 29 (a repeated pole splits by ~eps^(1/3): 1e-3 relative)
    assert_same_roots(sys_cl.poles(), d["poles_requested"], 1e-3)
    # Eq 37: from u the mechanism's zeros are ±1/Tc
    Tc = d["Tc"]
    assert_same_roots(ct.zeros(sys_cl), np.array([1 / Tc, -1 / Tc]), 1e-9)
    # the chosen qc -> y2 transfer function, coefficients descending as tf(num, den) takes them
    G = ct.tf(d["tf"]["num"], d["tf"]["den"])
    assert_same_roots(G.poles(), d["poles_requested"], 1e-3)
    assert_same_roots(G.zeros(), d["zeros"], 1e-6)
    assert ct.dcgain(G) == pytest.approx(d["dc_gain"], rel=1e-12)
    # its state-space realisation is the same system
    r = d["state_space"]["qc_to_q2"]
    G2 = ct.ss2tf(ct.ss(r["A"], r["B"], r["C"], r["D"]))
    for s in (0.3 + 2j, -1 + 7j):
        assert G2(s) == pytest.approx(G(s), rel=1e-9)
    # step info on the same time grid (python-control's definitions, sample for sample)
    si = d["step_info"]
    T = np.linspace(0.0, si["t_end"], si["samples"] + 1)
    theirs = ct.step_info(G, T=T)
    h = si["t_end"] / si["samples"]
    assert si["rise_time"] == pytest.approx(theirs["RiseTime"], abs=1.01 * h)
    assert si["settling_time"] == pytest.approx(theirs["SettlingTime"], abs=1.01 * h)
    assert si["overshoot"] == pytest.approx(theirs["Overshoot"], abs=1e-6)
    assert si["undershoot"] == pytest.approx(theirs["Undershoot"], abs=1e-6)
    assert si["peak"] == pytest.approx(theirs["Peak"], rel=1e-9)
    assert si["steady_state_value"] == pytest.approx(theirs["SteadyStateValue"], rel=1e-12)
    if si["overshoot"] > 0.1:  # a flat peak has no well-defined time
        assert si["peak_time"] == pytest.approx(theirs["PeakTime"], abs=1.01 * h)


def test_gain_sign_convention_is_python_controls_minus_K():
    ct = pytest.importorskip("control")
    d = tiptoe.design("models/flywheel.toml", POLES, ZEROS)
    p = d["state_space"]["plant"]
    K = ct.acker(p["A"], p["B"], d["poles_requested"].real)
    ours = -np.array([d["kdd"], d["kd"], d["kL"], d["kq"]])
    np.testing.assert_allclose(np.asarray(K).ravel(), ours, rtol=1e-9)
    assert all(ours > 0)


def assert_same_roots(got, want, rel):
    got, want = list(np.asarray(got, dtype=complex)), list(np.asarray(want, dtype=complex))
    assert len(got) == len(want), (got, want)
    scale = max(1.0, max(abs(w) for w in want))
    for w in want:
        k = int(np.argmin([abs(g - w) for g in got]))
        assert abs(got[k] - w) <= rel * scale, (got, want)
        got.pop(k)


# ---------------------------------------------------------------------------------------------
# The controller in a Python robot loop
# ---------------------------------------------------------------------------------------------


def test_controller_tick_balances_the_flywheel_in_a_python_loop():
    m = tiptoe.load_model("models/flywheel.toml")
    c = tiptoe.Controller(m, POLES, ZEROS)
    assert c.feedforward == pytest.approx((0.1, 0.0025))
    dt, q, qd = 1e-3, np.zeros(2), np.zeros(2)

    def smooth(t):  # 0 -> 0.5 rad over 1-1.5 s, smooth to the second derivative
        s = min(max((t - 1.0) / 0.5, 0.0), 1.0)
        v = s * s * s * (10 - 15 * s + 6 * s * s)
        dv = 30 * s * s * (1 - s) ** 2 / 0.5
        ddv = 60 * s * (1 - s) * (1 - 2 * s) / 0.25
        return 0.5 * v, 0.5 * dv, 0.5 * ddv

    for k in range(4000):
        tau = c.tick(q, qd, smooth(k * dt))  # no preview: the robot leans the wrong way first
        qdd = m.forward_dynamics(q, qd, np.array([0.0, tau[0]]))
        qd = qd + dt * qdd
        q = q + dt * qd
    assert q[1] == pytest.approx(0.5, abs=1e-3)
    assert q[0] == pytest.approx(0.0, abs=1e-3)
    assert c.signals["Tc"] == pytest.approx(0.319275, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# Bad input: exceptions with the library's messages
# ---------------------------------------------------------------------------------------------


def test_bad_input_raises_with_the_clis_message(cli):
    with pytest.raises(tiptoe.TiptoeError, match="not stable") as e:
        tiptoe.design("models/flywheel.toml", "-1/Tc,20,-20,-20")
    p = cli("design", "models/flywheel.toml", "--poles=-1/Tc,20,-20,-20", check=False)
    assert p.returncode != 0 and str(e.value) in p.stderr
    assert isinstance(e.value, ValueError)
    with pytest.raises(tiptoe.TiptoeError, match="did you mean `inertia`"):
        tiptoe.load_model({"body": [{"name": "a", "parent": "ground", "joint": "revolute", "mass": 1.0, "inertai": 0.1}]})
    with pytest.raises(tiptoe.TiptoeError, match="Tc is not real"):
        tiptoe.inspect("models/flywheel.toml", q=[3.0, 0.0])
    with pytest.raises(tiptoe.TiptoeError, match="2 joints"):
        tiptoe.inspect("models/flywheel.toml", q=[0.0])
    with pytest.raises(tiptoe.TiptoeError, match="no-such-file"):
        tiptoe.load_model("no-such-file.toml")
    with pytest.raises(tiptoe.TiptoeError, match="no variant is labelled"):
        tiptoe.simulate("scenarios/fig05-tracking.toml", variant="nope")
    with pytest.raises(tiptoe.TiptoeError, match="polse"):
        tiptoe.simulate({"name": "x", "model": "../models/flywheel.toml", "controller": {"polse": "-1"}}, base_dir="scenarios")
    c = tiptoe.Controller(tiptoe.load_model("models/flywheel.toml"), POLES, ZEROS)
    with pytest.raises(tiptoe.TiptoeError, match="length"):
        c.tick(np.zeros(3), np.zeros(2), (0.0, 0.0, 0.0))
    with pytest.raises(tiptoe.TiptoeError, match="not finite|is NaN|NaN"):
        c.tick(np.array([np.nan, 0.0]), np.zeros(2), (0.0, 0.0, 0.0))


def test_the_example_runs_and_plots(root, tmp_path):
    import runpy
    import sys

    out = tmp_path / "fig05.png"
    sys.argv = ["flywheel_fig05.py", str(out)]
    runpy.run_path(str(root / "crates" / "tiptoe-py" / "examples" / "flywheel_fig05.py"), run_name="__main__")
    assert out.stat().st_size > 10_000


def test_a_runs_step_info_is_python_controls_on_its_trajectory():
    """metrics.json's step_info of a run is python-control's step_info of the response's change
    y - y0 against the time since the step, on the trajectory's own samples."""
    ct = pytest.importorskip("control")
    checked = 0
    for scenario in ("scenarios/fig05-tracking.toml", "scenarios/fig12-step-comparison.toml"):
        checked += same_step_info_as_python_controls(ct, tiptoe.simulate(scenario, as_frame=False))
    assert checked >= 4  # fig05's three steps, fig12's two step-commanded controllers


def same_step_info_as_python_controls(ct, run):
    checked = 0
    for v in run.metrics["variants"]:
        tr = run.variants[v["label"]]
        for s in v["step_info"]:
            t, y = tr["t"], tr[s["coordinate"]]
            w = (t >= s["at"]) & (t < s["until"])
            T, dy = t[w] - t[w][0], y[w] - s["from"]
            theirs = ct.step_info(dy, T=T)
            assert s["rise_time"] == pytest.approx(theirs["RiseTime"], rel=1e-12, abs=1e-12)
            assert s["settling_time"] == pytest.approx(theirs["SettlingTime"], rel=1e-12, abs=1e-12)
            assert s["overshoot"] == pytest.approx(theirs["Overshoot"], rel=1e-9, abs=1e-12)
            assert s["undershoot"] == pytest.approx(theirs["Undershoot"], rel=1e-9, abs=1e-12)
            assert s["peak"] == pytest.approx(theirs["Peak"], rel=1e-12)
            assert s["peak_time"] == pytest.approx(theirs["PeakTime"], rel=1e-12, abs=1e-12)
            # python-control's values of the change; ours of the coordinate itself
            assert s["steady_state_value"] - s["from"] == pytest.approx(theirs["SteadyStateValue"], rel=1e-12)
            assert s["settling_min"] - s["from"] == pytest.approx(theirs["SettlingMin"], rel=1e-12, abs=1e-12)
            assert s["settling_max"] - s["from"] == pytest.approx(theirs["SettlingMax"], rel=1e-12, abs=1e-12)
            checked += 1
    return checked


# ---------------------------------------------------------------------------------------------
# Mechanisms with kinematic loops
# ---------------------------------------------------------------------------------------------


def test_a_loop_model_gives_the_clis_numbers_and_its_design(cli):
    lm = tiptoe.LoopModel.from_file("models/loops/four-bar.toml")
    assert (lm.dof, lm.independent, lm.dependent) == (2, [1, 2], [3, 4])
    got = tiptoe.inspect(lm, [0.0, 0.5], [0.1, -0.3], balanced=True)
    want = cli_json(cli, "inspect", "models/loops/four-bar.toml", "--q=0,0.5", "--qd=0.1,-0.3", "--balanced", "--json")
    for k in ("y", "q", "qd", "H", "C", "G", "g"):
        assert np.array_equal(got[k], np.asarray(want[k], dtype=float)), k
    for k in ("Y1", "Y2", "Tc", "Gv", "L", "D"):
        assert got[k] == want[k], k
    # the loop-closed forward dynamics inverts H_y ÿ + C_y = τ_y
    tau = np.array([0.3])
    ydd = lm.forward_dynamics(got["y"], got["yd"], tau)
    assert np.allclose(got["H"] @ ydd + got["C"], np.array([0.0, 0.3]), atol=1e-12)
    # the design is made at that balance model, through the same tiptoe.design as a tree's
    d = tiptoe.design(lm, POLES, ZEROS, q=[0.0, 0.5], balanced=True)
    assert d["Tc"] == got["Tc"]
    # a triple pole moves by ~ε^(1/3) under rounding, so compare the characteristic polynomials
    want_poly = np.poly([-1 / got["Tc"], -20, -20, -20])
    assert np.allclose(np.poly(d["poles"]).real, want_poly, rtol=1e-9), d["poles"]
    again = tiptoe.LoopModel.from_toml(lm.to_toml())
    assert np.array_equal(again.inspect([0.0, 0.5])["H"], lm.inspect([0.0, 0.5])["H"])


def test_loop_model_errors_are_python_exceptions_with_the_clis_message(cli):
    with pytest.raises(tiptoe.TiptoeError, match="no \\[\\[loop\\]\\] joints") as e:
        tiptoe.LoopModel.from_file("models/flywheel.toml")
    with pytest.raises(tiptoe.TiptoeError, match="kinematic loops"):
        tiptoe.load_model("models/loops/parallelogram.toml")
    lm = tiptoe.LoopModel.from_file("models/loops/four-bar.toml")
    with pytest.raises(tiptoe.TiptoeError, match="out of reach") as e:
        lm.inspect([0.0, -1.2])
    p = cli("inspect", "models/loops/four-bar.toml", "--q=0,-1.2", check=False)
    assert p.returncode != 0 and str(e.value) in p.stderr
    with pytest.raises(tiptoe.TiptoeError, match="entry 2 \\(crank\\) is NaN"):
        lm.inspect([0.0, float("nan")])
    with pytest.raises(ValueError, match="has 2 entries, expected 1"):
        lm.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(2))


def test_a_loop_mechanism_balances_in_a_python_robot_loop():
    # the four-term law (Eq 27) with the designed gains, Eq 49 on the loop-closed dynamics, and the
    # loop model's forward dynamics as the robot: a step of the hip settles at the command
    lm = tiptoe.LoopModel.from_file("models/loops/parallelogram.toml")
    d = tiptoe.design(lm, POLES)
    kdd, kd, kL, kq = d["kdd"], d["kd"], d["kL"], d["kq"]
    y, yd, u, h = np.zeros(2), np.zeros(2), 0.05, 1e-3
    for _ in range(1500):
        s = lm.inspect(y, yd)
        Lddd = kdd * s["Ldd"] + kd * s["Ld"] + kL * s["L"] + kq * (y[1] - u)
        out = lm.eq49(y, yd, Lddd)
        ydd = lm.forward_dynamics(y, yd, out["tau"])
        assert np.allclose(ydd, out["ydd"], atol=1e-9)
        yd = yd + h * ydd  # semi-implicit Euler
        y = y + h * yd
    assert abs(y[1] - u) < 1e-3 and abs(lm.inspect(y, yd)["com"][0]) < 1e-3
    with pytest.raises(tiptoe.TiptoeError, match="expected 2"):
        lm.eq49([0.0, 0.0, 0.0], [0.0, 0.0], 0.0)
