"""Handling-qualities criteria of a real JSBSim linearisation (sim.studies.hq)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.errors import TrimError
from sim.engine.spec import RunSpec
from sim.studies.hq import hq_for_scenario
from sim.studies.linear import linearise

pytestmark = pytest.mark.jsbsim


def _isa_true_airspeed_ft_s(cas_kt: float, altitude_ft: float) -> float:
    """True airspeed for a calibrated airspeed in the ICAO standard troposphere (ISO 2533).

    Impact pressure from the sea-level isentropic relation, then the Mach number at the local
    static pressure: qc = p0 ((1 + 0.2 (CAS/a0)^2)^3.5 - 1), M = sqrt(5 ((qc/p + 1)^(2/7) - 1)).
    """
    t0, p0, lapse, g, r = 288.15, 101325.0, 0.0065, 9.80665, 287.05287
    t = t0 - lapse * altitude_ft * 0.3048
    p = p0 * (t / t0) ** (g / (r * lapse))
    a0, a = math.sqrt(1.4 * r * t0), math.sqrt(1.4 * r * t)
    qc = p0 * ((1 + 0.2 * (cas_kt * 1852 / 3600 / a0) ** 2) ** 3.5 - 1)
    mach = math.sqrt(5 * ((qc / p + 1) ** (2 / 7) - 1))
    return mach * a / 0.3048


def test_c172p_loes_recovers_the_linearisation_short_period():
    """The bare c172p airframe is 2nd order + phugoid: the LOES's w_sp and zeta_sp are the
    fastest eigenvalue pair of JSBSim's A matrix (computed here by numpy), and the fit is exact."""
    spec = RunSpec.from_scenario("pitch_step")
    result, _ = hq_for_scenario(spec, orders=[1, 2, 8], fcs_delay=0.12)
    poles = np.linalg.eigvals(linearise(spec).A)
    sp = poles[np.argmax(np.abs(poles))]
    lo = result["exact"]["loes"]
    assert lo["w_sp_rad_s"] == pytest.approx(abs(sp), rel=1e-5)
    assert lo["zeta_sp"] == pytest.approx(-sp.real / abs(sp), rel=1e-5)
    assert lo["tau_e_s"] == pytest.approx(0.12, abs=1e-5)  # the --fcs-delay, found by the fit
    assert lo["mismatch"] < 1e-6
    # the trim point, 100 kt CAS at 3000 ft; JSBSim's atmosphere and trim agree with ISA to 2e-4
    assert result["plant"]["airspeed_ft_s"] == pytest.approx(_isa_true_airspeed_ft_s(100.0, 3000.0), rel=1e-3)
    assert result["exact"]["cap"]["cap"] > 0
    assert set(result["orders"]) == {"1", "2", "8"}
    # Padé-1 stands in for 0.12 s with an equivalent delay 3 % short; Padé-2 within 0.1 %
    assert abs(result["orders"]["1"]["loes"]["tau_e_s"] / 0.12 - 1) > 0.01
    assert abs(result["orders"]["2"]["loes"]["tau_e_s"] / 0.12 - 1) < 0.001
    assert result["min_order"]["loes"] == 2


def test_trim_failure_is_a_trim_error():
    spec = RunSpec.from_scenario("pitch_step", ["trim_overrides.speed_kts=25.0"])
    with pytest.raises(TrimError):
        hq_for_scenario(spec)


def test_c172p_nonlinear_pio_onset_at_the_linear_critical_gain():
    """The nonlinear JSBSim loop holds to the linearisation's PIO prediction: no PIO below the
    critical gain, a PIO (the run loop's detector) above it, at the predicted period."""
    from sim.studies.hq import pio_cross_check

    r = pio_cross_check(RunSpec.from_scenario("pitch_step"), factors=(0.9, 1.1))
    assert r["critical_kp_linear"] == pytest.approx(0.0695, rel=0.02)  # NOTES.md: ~0.07/deg
    below, above = r["runs"]
    assert not below["pio"] and above["pio"]
    assert r["onset_factor"] == 1.1
    assert above["period_s"] == pytest.approx(r["pio_period_linear_s"], rel=0.1)
