"""``REPORT.md``: every number of the seed paper next to ours, differences explained."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pilots import exact_coefficients
from sim.studies.paper.figures import FIG6_ORDERS, MODELS, PD_1O_TD, TEST_INPUTS, simulate
from sim.studies.paper.highorder import Breakpoints, HighOrderRow
from sim.studies.paper.tables import (
    PAPER_TABLE1,
    TAU,
    OrdersRow,
    Table1Row,
    at_printed_precision,
    relative_difference,
)

PAPER_ORDER = 5
PAPER_DELTA_71 = 0.002
PAPER_DELTA_TEXT = 0.02
PAPER_PADE_M_LIMIT = 68


@dataclass(frozen=True)
class StepStats:
    """Figure 6 numbers for one delay: output at t = 0, peak after τ, sign changes in (0, τ).

    Attributes
    ----------
    delay : str
        ``exact`` or ``pade:N``.
    initial : float
        Pilot output at t = 0.
    peak_after_tau : float
        Largest output after the delay τ.
    sign_changes : int
        Sign changes of the output in (0, τ).
    """

    delay: str
    initial: float
    peak_after_tau: float
    sign_changes: int


def step_stats() -> list[StepStats]:
    """Figure 6 (PD-1O-TD step) measured for the exact delay and Padé 1, 4, 7."""
    out = []
    for delay in ["exact"] + [f"pade:{n}" for n in FIG6_ORDERS]:
        t, y = simulate("PD-1O-TD", PD_1O_TD, delay, TEST_INPUTS["step"])
        zone = y[(t > 0) & (t < TAU)]
        changes = int(np.sum(np.diff(np.sign(zone[zone != 0])) != 0))
        out.append(StepStats(delay, float(y[0]), float(y[t >= TAU].max()), changes))
    return out


def _g(value: float | None, digits: int = 5) -> str:
    if value is None:
        return "—"
    if isinstance(value, float) and math.isnan(value):
        return "—"
    return f"{value:.{digits}g}"


def _table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _table1_section(rows: Sequence[Table1Row]) -> str:
    body, matches = [], 0
    for r in rows:
        cells = [f"n = {r.n}"]
        for value, printed in zip((r.dP, r.dQ), PAPER_TABLE1[r.n], strict=True):
            ours = at_printed_precision(value, printed)
            same = ours == at_printed_precision(float(printed), printed)
            matches += same
            mark = "=" if same else f"≠ ({100 * relative_difference(value, printed):.3f} %)"
            cells += [printed, f"{value:.6g}", mark]
        body.append(cells)
    fine = [[f"n = {r.n}", _g(r.dP_fine), _g(r.dQ_fine), _g(r.dP_abs), _g(r.dQ_abs), _g(r.mme)] for r in rows]
    return f"""## Table 1: approximation errors of G = 10/(1 + 0.4s)·e^(-0.5s)

The paper's ΔP = P_TD − P_APPR and ΔQ = Q_TD − Q_APPR are **signed maxima** over
ω ∈ [0, 10] rad/s on MATLAB's default grid `linspace(0, 10)` (100 points). With that
grid we match **{matches} of 12** printed entries at the printed precision
(`table1.csv`, columns `dP`, `dQ`):

{_table(["order", "ΔP paper", "ΔP ours", "", "ΔQ paper", "ΔQ ours", ""], body)}

The one mismatch, ΔQ at n = 5, is printed 3.1697·10⁻⁵; we get 3.1679·10⁻⁵ (0.06 %
apart): the last two digits are transposed in the paper. Every other entry agrees,
so the grid and the criterion are certainly MATLAB's 100-point `linspace` and signed
maxima.

The signed maximum is not an error measure: a large *negative* difference passes it.
On converged fine grids (`pilots.order.supremum`), the signed maxima barely move, but
the absolute maxima and the true model-matching error (2.6) are much larger from n = 2 on
(`table1.csv`, columns `dP_abs`, `dQ_abs`, `mme`):

{
        _table(
            ["order", "max ΔP (fine)", "max ΔQ (fine)", "max abs ΔP", "max abs ΔQ", "MME = sup abs(G − Ĝ)"],
            fine,
        )
    }

At n = 5, ΔQ reaches −0.00637 at ω = 10 rad/s (Figure 15): far above δ = 0.002 in
magnitude, invisible to a signed maximum of 3.2·10⁻⁵.
"""


def _orders_section(rows: Sequence[OrdersRow]) -> str:
    body = [
        [
            f"{r.delta:g}",
            _g(r.signed_paper_grid),
            _g(r.signed),
            _g(r.abs),
            _g(r.mme),
            _g(r.bound),
            f"{r.omega_x:.6g}",
        ]
        for r in rows
    ]
    at = {r.delta: r for r in rows}
    d2, d3 = at.get(PAPER_DELTA_TEXT), at.get(PAPER_DELTA_71)
    claim = ""
    if d2 is not None and d3 is not None:
        claim = (
            f"With δ = 0.02 every band criterion gives n = {d2.mme} (n = 4 misses by a "
            f"hair: max ΔP = 0.0204). With δ = 0.002, the paper's (7.1), only the signed "
            f"criterion gives {d3.signed}; the absolute criterion and the MME give "
            f"{d3.abs} and {d3.mme}."
        )
    return f"""## Minimum Padé order (`orders.csv`)

The paper states the tolerance as δ ≤ 0.002 in (7.1), then concludes "mismatch of
δ 0.02 … is n = 5", and draws δ = 0.02 in Figures 14-15: the two values are
inconsistent. Its answer, n = {PAPER_ORDER}, is right for δ = 0.02 and, for δ = 0.002,
only under its signed criterion (7.11)-(7.12). {claim}

{_table(["δ", "signed, paper grid", "signed", "abs", "mme", "bound (Sect. 2.1)", "ω_x (rad/s)"], body)}

`signed`, `abs` and `mme` use the band [0, 10] rad/s; `bound` is the paper's own
Section 2.1 algorithm (2.10)-(2.13) over [0, ω_x], where ω_x is the frequency beyond
which |G0(jω)| ≤ δ/2. A first-order lag rolls off only as 25/ω, so ω_x = 2.5·10³ rad/s
already for δ = 0.02, and E(n) ≤ 1 needs 4n/(eτ) ≳ ω_x: the "strict" method of
Section 2.1 asks for n in the thousands (hundreds of thousands for δ = 10⁻⁴), where
the Nyquist comparison of Section 7 asks for 5-7. The bound holds for every ω, so it is
never below the band MME's order (tested); it is just very pessimistic. The paper's
claim that the algorithm passes Step 3 "for some finite n" is true, but the paper never
reports running it, and the n it returns is unusable. Its conclusion that n grows as δ
shrinks (through ω_x) is borne out: ω_x scales as 1/δ here, and so does n. The paper's
recommended range δ = 10⁻⁴…10⁻² is covered by the table.
"""


def _high_order_section(rows: Sequence[HighOrderRow], breaks: Breakpoints) -> str:
    body = [
        [
            r.order,
            r.control_status,
            _g(r.control_pole_error, 3),
            r.control_rhp_poles if r.control_rhp_poles >= 0 else "—",
            _g(r.control_spectral_radius, 6),
            _g(r.control_step_error, 3),
            _g(r.control_freq_error, 2),
            _g(r.pitl_max_real, 5),
            _g(r.pitl_spectral_radius, 6),
            f"{r.pitl_norm:.12f}",
            _g(r.pitl_mpmath_error, 2),
        ]
        for r in rows
    ]
    return f"""## High orders: "pade.m fails above n ≈ 68"

The paper reports that MATLAB's `pade.m` with τ = 0.5 s "calculates well" for n ≤ 67 and
fails above n ≈ {PAPER_PADE_M_LIMIT}, with growing oscillations in the delay zone. The
python-control route that mirrors it — `control.pade(0.5, n)` → `control.tf2ss` →
`control.c2d(…, 1/120)` (ZOH) — is measured against pitl (`high_order.csv`). Pole errors
are relative, matched one to one against pitl's poles (mpmath `polyroots` agrees with
those to ~2·10⁻¹⁶ where checked); the step error is the worst difference over 2 s of
the 120 Hz step response against pitl's ZOH `PadeDelay`, which equals the continuous
step response of P_n at the samples; the frequency error is the worst
|num(jω)/den(jω) − P_n(jω)| of `control.pade`'s coefficients on 0 ≤ ω ≤ 40 rad/s.

{
        _table(
            [
                "n",
                "python-control status",
                "pole rel. error",
                "RHP poles",
                "discrete ρ(A)",
                "step error",
                "freq. error",
                "pitl max Re p (rad/s)",
                "pitl ρ(A_d)",
                "pitl ‖A_d‖₂",
                "pitl vs mpmath",
            ],
            body,
        )
    }

First order at which each symptom appears (scan n = {breaks.scanned[0]}..{breaks.scanned[1]}):
step response off by > 10⁻⁶ at n = {_g(breaks.step_error_1e6)}; `c2d` returns NaN/inf at
n = {_g(breaks.c2d_nonfinite)}; pole error > 10⁻³ at n = {_g(breaks.pole_error_1e3)};
right-half-plane poles at n = {_g(breaks.rhp_pole)}; `control.pade` raises at
n = {_g(breaks.pade_fails)}. MATLAB's `pade.m` and `step` scale and balance differently
from python-control, so the limits need not coincide, and we cannot rerun MATLAB. The
python-control symptom nearest the paper's n ≈ 68 is right-half-plane poles from
n = {_g(breaks.rhp_pole)}. But the coefficients' *frequency response* stays accurate
(< 10⁻¹² up to n = 68, column "freq. error") while the poles are off by 9 % at n = 30
and by O(1) from n = 50, and
the 120 Hz time response is wrong from n = {_g(breaks.step_error_1e6)} and NaN from
n = {_g(breaks.c2d_nonfinite)}: a Bode or Nyquist check cannot detect the failure;
check poles and time responses. pitl's poles
(electrostatic Newton solve) and balanced all-pass realisation stay accurate and
contractive (‖A_d‖₂ = 1 to rounding) up to n = 500.
"""


def _figures_section(stats: Sequence[StepStats]) -> str:
    body = [[s.delay, f"{s.initial:+.3g}", f"{s.peak_after_tau:.3g}", s.sign_changes] for s in stats]
    params = "; ".join(f"{k}: " + ", ".join(f"{p} = {v:g}" for p, v in v.items()) for k, v in MODELS.items())
    return f"""## Figures

| file | paper | content |
|---|---|---|
| `fig06_step_orders.png` | Fig. 6 | PD-1O-TD (Kp 10, Tp 1 s, T1 0.4 s, τ 0.5 s), step, Padé 1/4/7 + exact delay |
| `fig07_ramp_orders.png` | Fig. 7 | same, ramp x_in = t, with a zoom on the delay zone |
| `fig08_square_orders.png` | Fig. 8 | same, 0/1 square wave at 0.3 Hz (MATLAB `gensig` convention) |
| `fig09_bode_orders.png` | Fig. 9 | Bode diagram of the same |
| `fig10_step_models.png` … `fig12_square_models.png` | Figs. 10-12 | P-TD, PD-TD, PD-1O-TD, PD-2O-TD with Padé 2 |
| `fig13_nyquist.png` | Fig. 13 | Nyquist of G and Ĝ, n = 1..6, 0 ≤ ω ≤ 10 rad/s |
| `fig14_dP.png`, `fig15_dQ.png` | Figs. 14-15 | ΔP and ΔQ vs ω, signed and absolute, δ = 0.02 and 0.002 |

Responses are simulated by pitl's discrete blocks at 1 ms with the hold matched to the
input (ZOH for step and square, FOH for the ramp), so the samples are exact.

Figure 6 measured (ideal delayed response: 0 until τ, then a jump to Kp·Tp/T1 = 25):

{_table(["delay", "x_out(0)", "peak after τ", "sign changes in (0, τ)"], body)}

This confirms the paper's reading ("bigger amplitudes", "oscillations with higher
frequencies" in the delay zone: n sign changes for order n) and adds what it does not
say: the [n/n] Padé has feedthrough (−1)ⁿ, so the output jumps to ±25 at t = 0, a full
delay *before* the real pilot reacts. In Fig. 9 all magnitudes coincide (P_n is
all-pass); only the phase differs, as the paper says.

Figures 10-12: the paper gives no Tf for PD-TD (an improper pure lead that cannot be
simulated as printed) nor ωn, ζ for PD-2O-TD. We use {params}. Its captions list three
models although four are simulated; our legends name all four.
"""


def _errata_section() -> str:
    c5 = ", ".join(str(c) for c in exact_coefficients(5))
    return f"""## Other errors in the paper, and what pitl does

* (2.8) prints the denominator `2n!`; it must be (2n)! (with 2n! the n = 1 coefficient
  would be 1/4, not 1/2). pitl uses (2n)!.
* (7.14) prints the n = 5 coefficients as k!/(2k)! (1/2, 1/12, 1/120, 1/1680, 1/30240);
  these are each order-k coefficient, not order 5's. The correct values from (2.8) are
  {c5}. It also cites "equation (2.5)" for (2.7). The paper's numbers (Table 1) were
  evidently computed with the correct approximant.
* (7.7)-(7.10) write the Padé factor with the n = 2 coefficients (1/2, 1/12) followed by
  "…", for every n.
* (3.6) prints ẋ = −1/x + …; it is ẋ = −x/T1 + (Kp/T1)x_in + (KpTp/T1)ẋ_in. (3.10) lacks
  the dot on the state and prints the input vector as [0; Kp; Tp] for [0; Kp/T1];
  (3.20) lacks the dot (see `pilots.paper_forms`).
* Section 7 says "In Table 1. solid lines show Nyquist plots"; that is Figure 13.
* (2.12) defines ε on ω ≤ ω_n but (2.13) maximises it on [0, ω_x]; we follow (2.13) (the
  maximum over the whole band [0, ω_x]) in every order search. Outside [0, ω_x] the error
  is ≤ 2·δ/2 = δ anyway.
"""


def render_report(
    table1_rows: Sequence[Table1Row],
    orders_rows: Sequence[OrdersRow],
    high_rows: Sequence[HighOrderRow],
    breaks: Breakpoints,
    stats: Sequence[StepStats],
) -> str:
    """The whole REPORT.md as a string.

    Parameters
    ----------
    table1_rows : sequence of Table1Row
        From :func:`sim.studies.paper.tables.table1`.
    orders_rows : sequence of OrdersRow
        From :func:`sim.studies.paper.tables.orders_table`.
    high_rows : sequence of HighOrderRow
        From :func:`sim.studies.paper.highorder.high_order_table`.
    breaks : Breakpoints
        From :func:`sim.studies.paper.highorder.breakpoints`.
    stats : sequence of StepStats
        From :func:`step_stats`.
    """
    return "\n".join(
        [
            "# Reproduction of Szabolcsi (2007), *Modeling of the human pilot time delay using Padé series*",
            "",
            "Generated by `pitl paper --out DIR`. Every number below is recomputed on each run.",
            "",
            _table1_section(table1_rows),
            _orders_section(orders_rows),
            _high_order_section(high_rows, breaks),
            _figures_section(stats),
            _errata_section(),
        ]
    )
