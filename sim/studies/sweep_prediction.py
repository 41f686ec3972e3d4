"""The predicted minimum Padé order of every ``min_order.csv`` cell, from the sweep's own baselines.

For each grid point and τ, the exact-delay baseline the sweep flew (its log in
``DIR/runs``) and one linearisation of the aircraft give a
:class:`sim.studies.convergence.Prediction`; no Padé run is flown for it. Each cell of
``min_order.csv`` then gains ``predicted_min_order`` (the order predicted to keep max|Δθ|
below the tolerance) and ``limiting_regime`` (``fast``, ``slow`` or ``floor``, see
:data:`sim.studies.convergence.REGIMES`). A cell whose baseline has no usable log, or
whose aircraft cannot be linearised, gets empty values and the reason in ``prediction_note``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pilots.errors import PitlError
from sim.engine.spec import RunSpec

PREDICTED_COLUMNS = ("predicted_min_order", "limiting_regime", "prediction_note")
"""The columns :class:`SweepPredictor` adds to a ``min_order.csv`` row."""


class SweepPredictor:
    """Callable for :func:`sim.sweep.plots.min_order_table`: the predicted columns of one cell.

    Parameters
    ----------
    runs_dir : path
        The sweep's ``runs`` folder (``<baseline_id>.mcap`` is read from it).
    """

    def __init__(self, runs_dir: str | Path) -> None:
        self.runs_dir = Path(runs_dir)
        self._predictions: dict[str, Any] = {}
        self._models: dict[str, Any] = {}

    def __call__(self, pade_rows: Sequence[Mapping[str, Any]], tolerance: float) -> dict[str, Any]:
        """The predicted columns for the Padé rows of one grid point and τ, at ``tolerance`` deg.

        Parameters
        ----------
        pade_rows : sequence of mapping
            The summary rows of the cell's Padé runs (they name their ``baseline_id``).
        tolerance : float
            max|Δθ| in deg.
        """
        empty = dict.fromkeys(PREDICTED_COLUMNS, "")
        baseline = next((str(r.get("baseline_id") or "") for r in pade_rows if r.get("baseline_id")), "")
        if not baseline:
            return {**empty, "prediction_note": "no baseline"}
        prediction = self._prediction(baseline)
        if isinstance(prediction, str):
            return {**empty, "prediction_note": prediction}
        try:
            order = prediction.min_order(tolerance)
            regime = prediction.limiting_regime(tolerance)
        except PitlError as exc:
            return {**empty, "prediction_note": str(exc)}
        return {
            "predicted_min_order": "" if order is None else order,
            "limiting_regime": regime,
            "prediction_note": "",
        }

    def _prediction(self, baseline_id: str) -> Any:
        """The cell's Prediction, or a one-line reason why there is none (cached per baseline)."""
        if baseline_id not in self._predictions:
            self._predictions[baseline_id] = self._build(baseline_id)
        return self._predictions[baseline_id]

    def _build(self, baseline_id: str) -> Any:
        from sim.logs.run_log import load_run
        from sim.studies.convergence import Prediction
        from sim.studies.linear import linearise

        path = self.runs_dir / f"{baseline_id}.mcap"
        try:
            log = load_run(path)
            if log.status != "completed":
                return f"baseline {baseline_id} {log.status}"
            spec = RunSpec.from_config(log.spec, str(path))
            aircraft_key = _aircraft_key(spec)
            if aircraft_key not in self._models:
                self._models[aircraft_key] = linearise(spec)
            return Prediction(spec, log.signals, self._models[aircraft_key])
        except PitlError as exc:
            return f"baseline {baseline_id}: {exc}"


def _aircraft_key(spec: RunSpec) -> str:
    """What the linearisation depends on: aircraft, trim point and overrides, rate."""
    c = spec.config
    return repr((c["aircraft"], c["trim"], sorted(c.get("trim_overrides", {}).items()), c["rate_hz"]))
