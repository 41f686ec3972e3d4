"""Sweep grids: parse ``--orders``, ``--taus`` and ``--grid``, expand to run points.

Every point is a :class:`SweepPoint` (a RunSpec plus its coordinates); the exact-delay
run at each τ and grid combination is the baseline of the Padé runs sharing them.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from pilots import MAX_PADE_ORDER, DelaySpec
from pilots.errors import ConfigError
from sim.engine.spec import RunSpec

PITCH = "pitch"
"""The channel a sweep without ``--channel`` sweeps: the ``[pilot]`` loop (``pilot.delay``)."""
GLIDE_PATH = "glide_path"
"""A glide-path task's outer loop (``task.outer_pilot.delay``)."""


def logged_signals() -> frozenset[str]:
    """The signals a run's log holds under their own name (a measured ``p`` is not one)."""
    from sim.engine.plan import LOCALIZER_COLUMNS, LOGGED_COLUMNS  # the engine: loaded when needed

    return frozenset(name for name, _ in (*LOGGED_COLUMNS, *LOCALIZER_COLUMNS))


MAX_POINTS = 100_000
"""Most runs one sweep may have; every range and the grid's product is counted against it
before anything is expanded."""


def check_run_count(what: str, sizes: Sequence[int], axes: str) -> int:
    """The number of runs, the product of ``sizes``; refused above :data:`MAX_POINTS`.

    Counted before anything is expanded or flown (the sweep and the convergence study).

    Parameters
    ----------
    what : str
        What has the runs (``"sweep"``), for the message.
    sizes : sequence of int
        The length of each axis of the run grid.
    axes : str
        The axes' names, for the message (``"--taus × (--orders + baseline)"``).

    Returns
    -------
    int
        The number of runs.

    Raises
    ------
    ConfigError
        More than :data:`MAX_POINTS` runs, with each axis's size and the total.
    """
    total = math.prod(sizes)
    if total > MAX_POINTS:
        raise ConfigError(
            f"{what} has {' × '.join(str(n) for n in sizes)} = {total} runs ({axes}), "
            f"more than the {MAX_POINTS} allowed"
        )
    return total


def parse_orders(text: str) -> list[int]:
    """``"1-10"`` or ``"1,2,4"`` (or a mix, ``"1-3,8"``) -> sorted unique orders >= 1.

    Parameters
    ----------
    text : str
        The ``--orders`` value.

    Raises
    ------
    ConfigError
        On an empty list, a non-integer, a reversed range, more than ``MAX_PADE_ORDER``
        orders in a range, or an order outside 1..``MAX_PADE_ORDER``.
    """
    orders: set[int] = set()
    for part in (p.strip() for p in str(text).split(",")):
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ConfigError(f"--orders: {part!r} is not an integer or a range like 1-10") from None
        if b < a:
            raise ConfigError(f"--orders: range {part!r} is reversed")
        if b - a + 1 > MAX_PADE_ORDER:
            raise ConfigError(
                f"--orders: range {part!r} has {b - a + 1} orders, more than the {MAX_PADE_ORDER} allowed"
            )
        if a < 1:
            raise ConfigError(f"--orders: Padé order must be >= 1, got {a}")
        if b > MAX_PADE_ORDER:
            raise ConfigError(f"--orders: Padé order must be in 1..{MAX_PADE_ORDER}, got {b}")
        orders.update(range(a, b + 1))
    if not orders:
        raise ConfigError(f"--orders: empty order list {text!r}")
    return sorted(orders)


def _range_values(part: str, flag: str) -> list[float]:
    """``start:stop:step`` (stop included) -> its values, counted before they are made.

    Raises
    ------
    ConfigError
        A non-number, a step <= 0, a reversed range or more than ``MAX_POINTS`` values.
    """
    try:
        start, stop, step = (float(b) for b in part.split(":"))
    except ValueError:
        raise ConfigError(f"{flag}: {part!r} must be a number or start:stop:step") from None
    if not (step > 0 and math.isfinite(step) and math.isfinite(start) and math.isfinite(stop)):
        raise ConfigError(f"{flag}: step must be a finite number > 0 in {part!r}")
    span = (stop - start) / step + 1e-9
    if span < 0:
        raise ConfigError(f"{flag}: range {part!r} is reversed")
    if span + 1 > MAX_POINTS:
        raise ConfigError(
            f"{flag}: range {part!r} has {math.floor(span) + 1:.0f} values, more "
            f"than the {MAX_POINTS} allowed"
        )
    return [start + i * step for i in range(math.floor(span) + 1)]


def parse_taus(text: str) -> list[float]:
    """``"0.1:0.5:0.05"`` (start:stop:step, stop included) or ``"0.2,0.3"`` -> delays in s.

    Values are rounded to 12 significant digits so that ranges give clean, stable ids.

    Parameters
    ----------
    text : str
        The ``--taus`` value.

    Raises
    ------
    ConfigError
        On an empty list, a non-number, a step <= 0, a delay <= 0, or more than
        ``MAX_POINTS`` delays (counted before a range is expanded).
    """
    taus: list[float] = []
    for part in (p.strip() for p in str(text).split(",")):
        if not part:
            continue
        if part.count(":") == 2:
            taus.extend(_range_values(part, "--taus"))
        elif ":" in part:
            raise ConfigError(f"--taus: {part!r} must be a number or start:stop:step")
        else:
            try:
                taus.append(float(part))
            except ValueError:
                raise ConfigError(f"--taus: {part!r} is not a number or start:stop:step") from None
        if len(taus) > MAX_POINTS:
            raise ConfigError(f"--taus: {text!r} has more than {MAX_POINTS} delays, the most allowed")
    for tau in taus:
        if not (tau > 0 and math.isfinite(tau)):
            raise ConfigError(f"--taus: delay must be > 0 s, got {tau:g}")
    if not taus:
        raise ConfigError(f"--taus: empty delay list {text!r}")
    return sorted({float(f"{t:.12g}") for t in taus})


def parse_grid(items: Iterable[str]) -> dict[str, list[str]]:
    """``["pilot.params.Kp=0.04,0.12"]`` -> ``{"pilot.params.Kp": ["0.04", "0.12"]}``.

    Values are TOML literals (quote strings: ``pilot.kind="mod:Class"``); commas inside
    double quotes do not split. An unquoted ``start:stop:step`` (stop included) stands for
    its numbers.

    Parameters
    ----------
    items : iterable of str
        The ``--grid`` values, ``key=v1,v2,...`` each.

    Raises
    ------
    ConfigError
        A malformed item, a key given twice, a delay key, an empty list, or more than
        ``MAX_POINTS`` values in one key or in the grid's product (counted before a
        range or the product is expanded).
    """
    grid: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--grid: expected key=v1,v2,..., got {item!r}")
        if key in grid:
            raise ConfigError(f"--grid: key {key!r} given twice")
        if key.startswith("pilot.delay"):
            raise ConfigError(f"--grid: {key!r} is swept by --orders/--taus")
        parts: list[str] = []
        for value in (v.strip() for v in _split_values(values)):
            if value.count(":") == 2 and '"' not in value:
                parts += [f"{v:.12g}" for v in _range_values(value, f"--grid {key}")]
            elif value:
                parts.append(value)
            if len(parts) > MAX_POINTS:
                raise ConfigError(f"--grid {key}: more than {MAX_POINTS} values, the most allowed")
        if not parts:
            raise ConfigError(f"--grid: empty value list for {key!r}")
        grid[key] = parts
    size = math.prod(len(v) for v in grid.values())
    if size > MAX_POINTS:
        raise ConfigError(
            f"--grid: {' × '.join(str(len(v)) for v in grid.values())} = {size} "
            f"combinations, more than the {MAX_POINTS} allowed"
        )
    return grid


def _split_values(text: str) -> list[str]:
    out, cur, quoted = [], "", False
    for ch in text:
        if ch == '"':
            quoted = not quoted
        if ch == "," and not quoted:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    out.append(cur)
    return out


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes
    ----------
    spec : RunSpec
    order : int or None
        Padé order; None for the exact-delay baseline.
    tau : float
    grid : dict of str to str
        The ``--grid`` values of this point (TOML literals).
    baseline_id : str or None
        run_id of the exact run with the same τ and grid values (None for a baseline).
    channel : str or None
        The channel whose delay is swept (``--channel``); None: the pitch channel, and the
        summary has no ``channel`` column (the sweep is today's).
    """

    spec: RunSpec
    order: int | None
    tau: float
    grid: Mapping[str, str] = field(default_factory=dict)
    baseline_id: str | None = None
    channel: str | None = None

    @functools.cached_property
    def run_id(self) -> str:
        """The spec's run id (hashed once: a sweep asks for it often)."""
        return self.spec.run_id

    @property
    def is_baseline(self) -> bool:
        """Whether this is the exact-delay run the Padé runs of its τ and grid values compare to."""
        return self.order is None


def build_points(
    scenario: str,
    orders: Sequence[int],
    taus: Sequence[float],
    grid: Mapping[str, Sequence[str]] | None = None,
    *,
    overrides: Sequence[str] = (),
    duration: float | None = None,
    method: str | None = None,
    channel: str | None = None,
) -> list[SweepPoint]:
    """Expand the grid: per (grid values, τ) one exact baseline, then one run per order.

    Parameters
    ----------
    scenario : str
        The scenario's name (:meth:`RunSpec.from_scenario`).
    orders : sequence of int
        Padé orders (:func:`parse_orders`).
    taus : sequence of float
        Delays, s (:func:`parse_taus`).
    grid : mapping of str to sequence of str, optional
        ``--grid`` keys and their TOML literals (:func:`parse_grid`); every combination.
    overrides : sequence of str
        ``key=value`` overrides of every run.
    duration : float, optional
        Run length, s (default: the scenario's).
    method : str, optional
        The delays' discretisation method, baselines' and Padé runs' alike (default: the
        scenario's).
    channel : str, optional
        The channel whose delay takes the orders and τ (:func:`channel_names`); the others
        keep their scenario's delays. None: the pitch channel (``pilot.delay``).

    Raises
    ------
    ValueError
        Bad scenario/override values (from :meth:`RunSpec.from_scenario`).
    ConfigError
        An unknown ``channel`` (the message names the scenario's channels), more than ``MAX_POINTS`` runs (counted before anything is expanded), or two grid
        points that are the same run (``--grid k=0,0.0``: one run would be flown twice, by
        two workers writing one log).
    """
    grid = dict(grid or {})
    keys = list(grid)
    sizes = [len(grid[k]) for k in keys]
    check_run_count("sweep", [*sizes, len(taus), len(orders) + 1], "grid × --taus × (--orders + baseline)")
    combos = itertools.product(*(grid[k] for k in keys))
    points: list[SweepPoint] = []
    baselines: dict[str, SweepPoint] = {}
    for combo in combos:
        values = dict(zip(keys, combo, strict=True))
        extra = list(overrides) + [f"{k}={v}" for k, v in values.items()]
        base = RunSpec.from_scenario(scenario, extra, duration=duration)
        config = base.to_dict()
        path = delay_path(config, channel)
        swept = ".".join((*path, "delay"))
        for key in keys:
            if key.startswith(swept):
                raise ConfigError(f"--grid: {key!r} is swept by --orders/--taus (--channel {channel})")
        dmethod = method or _table(config, path)["delay"]["method"]
        for tau in taus:
            baseline = SweepPoint(
                _with_delay(config, DelaySpec("exact", tau, None, dmethod), path),
                None,
                tau,
                values,
                channel=channel,
            )
            first = baselines.setdefault(baseline.run_id, baseline)
            if first is not baseline:
                raise ConfigError(
                    f"{_point_text(first)} and {_point_text(baseline)} are the same run: give each value once"
                )
            points.append(baseline)
            for order in orders:
                spec = _with_delay(config, DelaySpec("pade", tau, order, dmethod), path)
                points.append(SweepPoint(spec, order, tau, values, baseline.run_id, channel))
    return points


def _point_text(point: SweepPoint) -> str:
    """``--grid k=v ... --taus τ`` of a baseline point, for messages."""
    values = " ".join(f"--grid {k}={v}" for k, v in point.grid.items())
    return f"{values} --taus {point.tau:g}".strip()


def channel_names(config: Mapping[str, Any]) -> list[str]:
    """The channels of a run whose delay a sweep can take: ``glide_path`` (a glide-path task's
    outer loop), ``pitch`` (the ``[pilot]`` loop), then each ``[task.channels.NAME]``.

    Parameters
    ----------
    config : Mapping
        A RunSpec's configuration.
    """
    task = config["task"]
    names = [GLIDE_PATH] if task["type"] == "glide_path" else []
    return [*names, PITCH, *(task.get("channels") or {})]


def delay_path(config: Mapping[str, Any], channel: str | None) -> tuple[str, ...]:
    """The keys of the table holding ``channel``'s ``delay`` table in ``config``.

    Parameters
    ----------
    config : Mapping
        A RunSpec's configuration.
    channel : str or None
        A name of :func:`channel_names`; None is ``pitch``.

    Returns
    -------
    tuple of str
        ``("pilot",)``, ``("task", "outer_pilot")`` or ``("task", "channels", NAME)``.

    Raises
    ------
    ConfigError
        ``channel`` is none of the run's channels (the message names them), or it measures a
        signal the log does not hold (``p``: its deviation could not be compared).
    """
    if channel is None or channel == PITCH:
        return ("pilot",)
    names = channel_names(config)
    if channel not in names:
        raise ConfigError(
            f"--channel: {config['name']!r} has no channel {channel!r}; its channels are {', '.join(names)}"
        )
    if channel == GLIDE_PATH:
        return ("task", "outer_pilot")
    measured = config["task"]["channels"][channel]["measured"]
    if measured not in logged_signals():  # the deviation compares the logged measured signal
        raise ConfigError(
            f"--channel: channel {channel!r} measures {measured!r}, which the log does not hold, so "
            "its deviation cannot be compared; sweep a channel measuring a logged signal"
        )
    return ("task", "channels", channel)


def _table(config: Mapping[str, Any], path: Sequence[str]) -> Mapping[str, Any]:
    for key in path:
        config = config[key]
    return config


def _with_delay(config: Mapping[str, Any], delay: DelaySpec, path: Sequence[str] = ("pilot",)) -> RunSpec:
    """``RunSpec(config).with_delay(delay)`` without its deep copy, on the delay table under
    ``path`` (:func:`delay_path`): the specs of one sweep share every table but those on the
    path and the delay (nothing changes a spec's config)."""
    fields = {"kind": delay.kind, "order": delay.order, "tau": delay.tau, "method": delay.method}

    def put(table: Mapping[str, Any], keys: Sequence[str]) -> dict[str, Any]:
        if not keys:
            return {**table, "delay": {**table["delay"], **fields}}
        return {**table, keys[0]: put(table[keys[0]], keys[1:])}

    return RunSpec(put(config, path))
