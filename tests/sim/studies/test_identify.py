"""sim.studies.identify: pitl runs with known pilots, and a CSV from an independent simulation.

Truth the code did not write:
* the pilot that flew a JSBSim run (its spec), for ``pitch_sum_of_sines`` runs of two base
  periods (the first is the run-in);
* a compensatory loop around K/s and K/s² simulated here with scipy (the pilot and the
  plant discretised exactly by ``scipy.signal.cont2discrete`` at 1 kHz, the delay an
  integer-sample buffer), sampled at 100 Hz and written to CSV;
* python-control's Padé approximant, for the bias of identifying a Padé-n pilot with
  the exact-delay model.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete, tf2ss

from pilots.errors import ConfigError
from pilots.identification import DescribingFunction, PilotModel, Window, fit
from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import identification_path
from sim.studies.identify import (
    csv_source,
    identify_inputs,
    load_inputs,
    pade_bias,
    store_beside_logs,
)

PD1O = {"Kp": 0.02, "Tp": 0.5, "T1": 0.1}
JSON_KEYS = {
    "model",
    "params",
    "stderr",
    "vaf_pct",
    "cost",
    "frequencies_rad_s",
    "describing_function",
    "coherence",
}


def fly(tmp_path, name, kind, params, extra=()):
    """A pitch_sum_of_sines run of two base periods (120 s) with the given pilot, logged."""
    table = "{" + ",".join(f"{k}={v}" for k, v in params.items()) + "}"
    spec = RunSpec.from_scenario(
        "pitch_sum_of_sines", ["duration_s=120", f"pilot.kind={kind}", f"pilot.params={table}", *extra]
    )
    result = run_logged(spec, tmp_path, name=name)
    assert result.status == "completed", result.reason
    return result.log_path


@pytest.fixture(scope="module")
def pd_log(tmp_path_factory):
    return fly(tmp_path_factory.mktemp("pd"), "pd", "PD-1O-TD", PD1O)


@pytest.mark.jsbsim
def test_a_flown_pd_1o_td_pilot_is_given_back(pd_log):
    ident = identify_inputs(load_inputs([pd_log]))  # the model defaults to the log's pilot kind
    r = ident.result
    assert JSON_KEYS <= set(r) and r["model"] == "PD-1O-TD"
    assert r["params"]["Kp"] == pytest.approx(PD1O["Kp"], rel=0.02)
    assert r["params"]["tau"] == pytest.approx(0.3, abs=0.005)
    assert r["params"]["Tp"] == pytest.approx(PD1O["Tp"], rel=0.02)
    assert r["params"]["T1"] == pytest.approx(PD1O["T1"], rel=0.05)
    assert r["window_s"] == pytest.approx([60.0, 120.0])
    assert len(r["frequencies_rad_s"]) == 8 and r["vaf_pct"] > 99.0
    assert r["truth"]["kind"] == "PD-1O-TD"
    written = store_beside_logs(ident)
    assert written == [identification_path(pd_log)] and written[0].name == "pd.identify.json"
    assert json.loads(written[0].read_text()) == json.loads(json.dumps(r))


@pytest.mark.jsbsim
def test_a_neuromuscular_pilot_is_identified_with_nms(tmp_path):
    """precision with TN = 0.1 ms is PD-1O-TD+nms with 0.1 ms more delay."""
    truth = {"Kp": 0.02, "TL": 0.5, "TI": 0.1, "TN": 1e-4, "wn": 12.0, "zeta": 0.3}
    log = fly(tmp_path, "nms", "precision", truth)
    sources = load_inputs([log])
    with_nms = identify_inputs(sources, "PD-1O-TD+nms").result
    p = with_nms["params"]
    assert p["Kp"] == pytest.approx(0.02, rel=0.02)
    assert p["tau"] == pytest.approx(0.3 + 1e-4, abs=0.005)
    assert p["wnm"] == pytest.approx(12.0, rel=0.05) and p["zetanm"] == pytest.approx(0.3, rel=0.1)
    without = identify_inputs(sources, "PD-1O-TD").result
    assert without["cost"] > 100 * with_nms["cost"]  # the second order is needed to explain the lines


def sum_of_sines(t, seed=4, harmonics=(2, 3, 5, 8, 13, 21, 34, 55)):
    """Harmonics of 2π/40 s (default 0.31 .. 8.6 rad/s), flat below 1.5 rad/s, 0.2 above."""
    w = 2 * np.pi / 40.0 * np.asarray(harmonics)
    amps = np.where(w < 1.5, 1.0, 0.2)
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, w.size)
    return w, np.sum(amps[:, None] * np.sin(w[:, None] * t[None, :] + phases[:, None]), axis=0)


def simulate_loop(plant_num, plant_den, pilot, tau, duration=80.0, disturbance=None):
    """Compensatory loop e = f - y, u = Yp(e) delayed by tau, y = plant(u + d): 1 kHz, sampled at 100 Hz.

    ``disturbance``: harmonics of a second sum of sines d added to the plant's input.
    """
    dt = 1e-3
    t = np.arange(round(duration / dt) + 1) * dt
    w, f = sum_of_sines(t)
    d = np.zeros(t.size) if disturbance is None else 0.5 * sum_of_sines(t, 9, disturbance)[1]
    kp, tp, t1 = pilot
    Ae, Be, Ce, De, _ = cont2discrete(tf2ss([kp * tp, kp], [t1, 1.0]), dt, method="foh")
    Ap, Bp, Cp, _, _ = cont2discrete(tf2ss(plant_num, plant_den), dt, method="zoh")
    lag = round(tau / dt)
    xe, xp = np.zeros(Ae.shape[0]), np.zeros(Ap.shape[0])
    e, u, v = np.zeros(t.size), np.zeros(t.size), np.zeros(t.size)
    Ae, Be, Ce, Ap, Bp, Cp = Ae, Be[:, 0], Ce[0], Ap, Bp[:, 0], Cp[0]
    De = float(De[0, 0])
    for k in range(t.size):
        e[k] = f[k] - Cp @ xp
        v[k] = Ce @ xe + De * e[k]
        xe = Ae @ xe + Be * e[k]
        u[k] = v[k - lag] if k >= lag else 0.0
        xp = Ap @ xp + Bp * (u[k] + d[k])
    keep = slice(None, None, 10)
    if disturbance is not None:
        return w, t[keep], e[keep], u[keep], f[keep], d[keep]
    return w, t[keep], e[keep], u[keep], f[keep]


@pytest.mark.parametrize(
    ("plant", "pilot"),
    [
        (([1.0], [1.0, 0.0]), (2.0, 0.3, 0.2)),  # K/s: crossover near 2 rad/s
        (([1.0], [1.0, 0.0, 0.0]), (1.0, 1.5, 0.1)),  # K/s²: the pilot leads
    ],
    ids=["K/s", "K/s2"],
)
def test_a_csv_from_an_independent_simulation_is_identified(tmp_path, plant, pilot):
    tau = 0.25
    w, t, e, u, f = simulate_loop(*plant, pilot, tau)
    assert np.max(np.abs(e)) < 10 * np.max(np.abs(f))  # the loop is stable
    path = tmp_path / "loop.csv"
    np.savetxt(
        path, np.column_stack([t, e, u, f]), delimiter=",", header="t,err,out,ref", comments="", fmt="%.12g"
    )
    kp, tp, t1 = pilot
    for source in (
        csv_source(path, "t", "err", "out", forcing=["ref"]),  # lines from the forcing's spectrum
        csv_source(path, "t", "err", "out", frequencies=[w]),
    ):
        r = identify_inputs([source], "PD-1O-TD").result
        assert r["frequencies_rad_s"] == pytest.approx(list(w), rel=1e-9)
        assert r["window_s"] == pytest.approx([40.0, 80.0])
        assert r["params"]["Kp"] == pytest.approx(kp, rel=0.02)
        assert r["params"]["tau"] == pytest.approx(tau, abs=0.005)
        assert r["params"]["Tp"] == pytest.approx(tp, rel=0.02)
        assert r["params"]["T1"] == pytest.approx(t1, rel=0.05)
        assert r["vaf_pct"] > 99.0


def test_target_and_disturbance_lines_are_both_identified(tmp_path):
    """A disturbance on interleaved lines at the plant input: H_p at both sets of lines."""
    harmonics = (4, 6, 10, 16, 27, 44)  # between the target's 2, 3, 5, 8, 13, 21, 34, 55
    _, t, e, u, f, d = simulate_loop([1.0], [1.0, 0.0], (2.0, 0.3, 0.2), 0.25, disturbance=harmonics)
    path = tmp_path / "two.csv"
    np.savetxt(
        path, np.column_stack([t, e, u, f, d]), delimiter=",", header="t,e,u,ft,fd", comments="", fmt="%.12g"
    )
    r = identify_inputs([csv_source(path, "t", "e", "u", forcing=["ft", "fd"])], "PD-1O-TD").result
    lines = np.round(np.array(r["frequencies_rad_s"]) * 40 / (2 * np.pi)).astype(int)
    assert [x for x, s in zip(lines, r["sets"], strict=True) if s == "disturbance"] == list(harmonics)
    assert sorted(lines) == sorted([2, 3, 5, 8, 13, 21, 34, 55, *harmonics])
    s = 1j * np.array(r["frequencies_rad_s"])
    truth = 2.0 * (1 + 0.3 * s) / (1 + 0.2 * s) * np.exp(-0.25 * s)
    measured = np.array([complex(a, b) for a, b in r["describing_function"]])
    np.testing.assert_allclose(measured, truth, rtol=1e-4)
    assert r["params"]["Kp"] == pytest.approx(2.0, rel=0.02)
    assert r["params"]["tau"] == pytest.approx(0.25, abs=0.005)


def test_csv_inputs_are_checked(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,err,out\n0,1,2\n0.01,nan,2\n")
    with pytest.raises(ConfigError, match="no column 'ref'"):
        csv_source(path, "t", "err", "out", forcing=["ref"])
    with pytest.raises(ConfigError, match="NaN"):
        csv_source(path, "t", "err", "out", frequencies=[[1.0]])
    path.write_text("t,err,out\n0,1,x\n")
    with pytest.raises(ConfigError, match="row 2: 'x' is not a number"):
        csv_source(path, "t", "err", "out", frequencies=[[1.0]])
    with pytest.raises(ConfigError, match="needs --time"):
        load_inputs([path], error="err", output="out")
    path.write_text(
        "t,err,out\n" + "".join(f"{i / 10},{np.sin(i / 10)},{np.cos(i / 10)}\n" for i in range(100))
    )
    with pytest.raises(ConfigError, match="--model is needed"):
        identify_inputs([csv_source(path, "t", "err", "out", frequencies=[[1.0]])])
    one, two = (
        csv_source(path, "t", "err", "out", frequencies=lines) for lines in ([[1.0, 2.0]], [[1.0, 2.0, 3.0]])
    )
    with pytest.raises(ConfigError, match="must share the forcing lines"):
        identify_inputs([one, two], "P-TD")


@pytest.mark.jsbsim
def test_pade_bias_matches_the_frequency_domain_prediction():
    """A Padé-1 pilot looks like a shorter delay; Padé-8 is the exact delay at these lines."""
    rows = {r["order"]: r for r in pade_bias(taus=[0.3], orders=[1, 8])}
    assert all(r["status"] == "completed" for r in rows.values())
    # prediction: fit the exact-delay model to P-TD × python-control's Padé-1 at the same lines
    w = np.array([0.2094395, 0.3141593, 0.4188790, 0.7330383, 1.1519173, 1.6755161, 2.6179939, 3.9793507])
    num, den = control.pade(0.3, 1)
    h = 0.04 * np.array([complex(control.tf(num, den)(1j * x)) for x in w])
    zero = np.zeros(w.size)
    df = DescribingFunction(
        w, h, zero, zero + 1, ("target",) * w.size, Window(0, 7200, 7200, 1 / 120), 1, zero
    )
    predicted = fit(df, PilotModel.parse("P-TD"))
    assert rows[1]["tau_hat"] == pytest.approx(predicted.params["tau"], abs=0.002)
    assert rows[1]["kp_hat"] == pytest.approx(predicted.params["Kp"], rel=0.01)
    assert rows[1]["tau_hat"] < 0.3 - 0.005
    assert rows[8]["tau_hat"] == pytest.approx(0.3, abs=0.005)
    assert rows[8]["kp_bias_pct"] == pytest.approx(0.0, abs=2.0)


@pytest.mark.jsbsim
@pytest.mark.slow
@pytest.mark.parametrize("ratio", [0.1, 0.3])
def test_with_remnant_the_truth_is_inside_the_reported_intervals(tmp_path, ratio):
    """Four seeds of remnant: each record's estimate within 3σ, their average within 2σ."""
    logs = [
        fly(tmp_path, f"r{seed}", "PD-1O-TD", PD1O, [f"pilot.remnant={{ratio={ratio}}}", f"seed={seed}"])
        for seed in range(4)
    ]
    sources = load_inputs(logs)
    truth = PD1O | {"tau": 0.3}
    singles = [identify_inputs([s]).result for s in sources]
    for r in singles:
        assert min(r["coherence"]) < 0.999  # the remnant is there
        for name in ("Kp", "tau"):
            assert abs(r["params"][name] - truth[name]) <= 3 * r["stderr"][name], (
                name,
                r["params"],
                r["stderr"],
            )
    average = identify_inputs(sources).result
    assert average["n_records"] == 4
    for name in ("Kp", "tau"):
        assert abs(average["params"][name] - truth[name]) <= 2 * average["stderr"][name], (name, average)
        assert average["stderr"][name] < 0.75 * np.median([r["stderr"][name] for r in singles])
