"""Pilot models: transfer functions, DC gain, high-frequency behaviour, discrete blocks."""

import control
import numpy as np
import pytest

from pilots import KINDS, DelaySpec, PilotSpec

DT = 1 / 120
PARAMS = {
    "P-TD": {"Kp": 2.0},
    "PD-TD": {"Kp": 2.0, "Tp": 0.5},
    "PD-1O-TD": {"Kp": 10.0, "Tp": 1.0, "T1": 0.4},
    "P-1O-TD": {"Kp": 10.0, "T1": 0.4},
    "PD-2O-TD": {"Kp": 2.0, "Tp": 0.5, "wn": 10.0, "zeta": 0.7},
    "precision": {"Kp": 2.0, "TL": 0.5, "TI": 0.1, "TN": 0.1, "wn": 16.0, "zeta": 0.7},
}
DC_GAIN = {k: v["Kp"] for k, v in PARAMS.items()}
# |E(jw)| * w^k tends to a constant as w -> inf
HF_SLOPE = {"P-TD": 0, "PD-TD": 0, "PD-1O-TD": 0, "P-1O-TD": -1, "PD-2O-TD": -1, "precision": -3}
HF_GAIN = {
    "P-TD": 2.0,
    "PD-TD": 2.0 * 0.5 / 0.01,
    "PD-1O-TD": 10 * 1 / 0.4,
    "P-1O-TD": 10 / 0.4,
    "PD-2O-TD": 2.0 * 100 * 0.5,
    "precision": 2.0 * 0.5 * 256 / (0.1 * 0.1),
}


@pytest.mark.parametrize("kind", PARAMS)
def test_dc_gain_and_high_frequency_behaviour(kind):
    spec = PilotSpec(kind, PARAMS[kind], DelaySpec("exact", 0.3))
    assert abs(spec.frequency_response(0.0)) == pytest.approx(DC_GAIN[kind], rel=1e-12)
    w = 1e6
    assert abs(spec.frequency_response(w)) * w ** -HF_SLOPE[kind] == pytest.approx(HF_GAIN[kind], rel=1e-3)
    # the exact delay only adds phase -w*tau
    eq = spec.with_delay(DelaySpec("none")).frequency_response(2.0)
    assert spec.frequency_response(2.0) == pytest.approx(eq * np.exp(-0.6j), rel=1e-12)


@pytest.mark.parametrize("kind", PARAMS)
def test_pade_transfer_function_matches_frequency_response(kind):
    spec = PilotSpec(kind, PARAMS[kind], DelaySpec("pade", 0.3, 3))
    tf = spec.transfer_function()
    w = np.array([0.1, 1.0, 5.0, 20.0])
    np.testing.assert_allclose(tf(1j * w), spec.frequency_response(w), rtol=1e-9)
    assert tf.dcgain() == pytest.approx(DC_GAIN[kind])


@pytest.mark.parametrize("kind", PARAMS)
@pytest.mark.parametrize("delay", ["exact", "pade:6"])
def test_discrete_block_settles_to_dc_gain_after_the_delay(kind, delay):
    spec = PilotSpec(kind, PARAMS[kind], DelaySpec.parse(delay, 0.3))
    y = spec.build(DT).simulate(np.ones(int(8 / DT)))
    assert y[-1] == pytest.approx(DC_GAIN[kind], rel=1e-4)
    if delay == "exact":
        np.testing.assert_array_equal(y[:36], 0.0)  # nothing before tau = 36 samples


@pytest.mark.parametrize("kind", PARAMS)
def test_discrete_block_matches_continuous_simulation(kind):
    spec = PilotSpec(kind, PARAMS[kind], DelaySpec("pade", 0.3, 4))
    t = np.arange(600) * DT
    u = np.sin(1.5 * t) * (1 - np.exp(-t))
    y = spec.build(DT).simulate(u)
    ref = control.forced_response(spec.transfer_function(), t, u).outputs
    # FOH is exact for piecewise-linear input; smooth input -> tiny error
    assert np.max(np.abs(y - ref)) < 2e-3 * np.max(np.abs(ref))


def test_crossover_equalisers_follow_the_controlled_element():
    def eq(element, **extra):
        return PilotSpec("crossover", {"Kp": 3.0, "element": element, **extra}, DelaySpec("none"))

    w = 1e-3
    assert abs(eq("gain").frequency_response(w)) * w == pytest.approx(3.0, rel=1e-9)  # Kp/s
    assert eq("rate").frequency_response(w) == pytest.approx(3.0)  # Kp
    assert abs(eq("acceleration").frequency_response(w)) / w == pytest.approx(3.0, rel=1e-3)  # Kp s
    sp = eq("short_period", TI=0.2)
    assert sp.frequency_response(5.0) == pytest.approx(3.0 / (1 + 1j))  # Kp/(TI s + 1)
    # McRuer: with the matching element, Yp*Yc ~ K*Kp/s * e^{-s tau}
    yc = {"gain": lambda s: 2.0, "rate": lambda s: 2.0 / s, "acceleration": lambda s: 2.0 / s**2}
    for element, plant in yc.items():
        s = 1j * 3.0
        loop = eq(element).frequency_response(3.0) * plant(s)
        assert abs(loop * s) == pytest.approx(6.0, rel=1e-3), element


def test_improper_pd_td_gets_documented_filter_pole():
    spec = PilotSpec("PD-TD", {"Kp": 1.0, "Tp": 1.0}, DelaySpec("none"))
    assert spec.params["Tf"] == 0.01
    assert spec.equaliser().poles() == pytest.approx([-100.0])


def test_exact_delay_has_no_rational_transfer_function():
    spec = PilotSpec("P-TD", {"Kp": 1.0})
    with pytest.raises(ValueError, match="order=N"):
        spec.transfer_function()
    assert spec.transfer_function(order=2).dcgain() == pytest.approx(1.0)


def test_block_state_splits_equaliser_and_delay():
    block = PilotSpec("PD-1O-TD", PARAMS["PD-1O-TD"], DelaySpec("pade", 0.3, 5)).build(DT)
    assert block.equaliser_order == 1
    block.simulate(np.ones(10))
    assert block.state.shape == (6,)
    block.reset()
    assert not block.state.any()


@pytest.mark.parametrize(
    "kind, params, match",
    [
        ("PD-9", {"Kp": 1}, "unknown pilot kind 'PD-9'"),
        ("P-TD", {}, "needs parameter 'Kp'"),
        ("P-TD", {"Kp": 1, "Tp": 1}, "no parameter 'Tp'"),
        ("PD-1O-TD", {"Kp": 1, "Tp": -1, "T1": 0.1}, r"Tp must be a number in \[0.0001, 1000\] s, got -1"),
        ("PD-1O-TD", {"Kp": 1, "Tp": 1, "T1": 0.0}, r"T1 must be a number in \[0.0001, 1000\] s, got 0.0"),
        ("P-TD", {"Kp": float("nan")}, r"Kp must be a number in \[-10000, 10000\], got nan"),
        ("crossover", {"Kp": 1, "element": "jerk"}, "element must be one of"),
    ],
)
def test_bad_parameters_are_named(kind, params, match):
    with pytest.raises(ValueError, match=match):
        PilotSpec(kind, params)


def test_kinds_are_complete():
    assert set(KINDS) == {"P-TD", "PD-TD", "PD-1O-TD", "P-1O-TD", "PD-2O-TD", "crossover", "precision"}


@pytest.mark.parametrize(
    ("kind", "params"),
    [
        ("P-TD", {"Kp": 0.04}),
        ("PD-TD", {"Kp": 2.0, "Tp": 0.5, "Tf": 0.02}),
        ("PD-2O-TD", {"Kp": 1.0, "Tp": 0.3, "wn": 8.0, "zeta": 0.6}),
    ],
)
def test_a_pilot_spec_survives_pickle(kind, params):
    """A spec crosses a process boundary (a sweep worker, a command's figure process) whole."""
    import pickle

    spec = PilotSpec(kind, params, DelaySpec("pade", 0.25, 3, "zoh"))
    back = pickle.loads(pickle.dumps(spec))
    assert back == spec
    assert type(back.params) is type(spec.params)  # still read-only
    with pytest.raises(TypeError):
        back.params["Kp"] = 1.0  # type: ignore[index]
