"""RunSpec: everything that defines one run, resolved from a scenario and overrides.

A RunSpec is a frozen, JSON-serialisable description. Two equal specs give
bit-identical runs; ``run_id`` is a hash of the canonical JSON.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import aircraft as catalogue
import scenarios
from pilots import DelaySpec, PilotSpec, as_real_number
from pilots.errors import ConfigError, ConfigTypeError

HUMAN_KIND = "human"
"""``pilot.kind`` of a person flying: the stick of ``pilot.input`` is the pilot output."""


def _frozen(value: Any) -> Any:
    return json.loads(json.dumps(value))


def _checked_pilot(key: str, source: str, build: Callable[[], object]) -> None:
    """Build a pilot spec; a ConfigError names the scenario key and source it came from."""
    try:
        build()
    except ConfigError as exc:
        raise ConfigError(f"{source}: {key!r}: {exc}") from None


def _with_human_input(config: Mapping[str, Any]) -> Mapping[str, Any]:
    """``config`` with an empty ``pilot.input`` table (every default) when a person flies without one."""
    pilot = config.get("pilot")
    if not isinstance(pilot, Mapping) or pilot.get("kind") != HUMAN_KIND or pilot.get("input") is not None:
        return config
    return {**config, "pilot": {**pilot, "input": {}}}


def _check_channel(name: str, channel: Mapping[str, Any], source: str, task: Mapping[str, Any]) -> None:
    """A ``[task.channels.NAME]`` table names a free channel, a measured signal (a beam's only
    where the task has it), an effector no other channel drives (or none: an outer loop), and a
    pilot within its ranges (or a user class)."""
    from sim.engine.plan import EFFECTOR_NAMES, GLIDE_PATH_CHANNEL, MEASURED, PITCH_CHANNEL, READS

    where = f"{source}: 'task.channels.{name}"
    if name in (PITCH_CHANNEL, GLIDE_PATH_CHANNEL):
        raise ConfigError(f"{where}': the name {name!r} is the [pilot] loop's; choose another")
    localizer = task.get("localizer") is not None
    glide = task["type"] == "glide_path"
    measurable = [
        m
        for m in MEASURED
        if m in READS or localizer or (glide and m in ("gs_dev_ft", "gs_dev_deg", "gs_dots"))
    ]
    if channel["measured"] not in measurable:
        raise ConfigError(
            f"{where}.measured' must be one of {', '.join(measurable)}, got {channel['measured']!r}"
        )
    drivable = [e for e in EFFECTOR_NAMES if e != "elevator"]  # the [pilot] loop drives the elevator
    if channel.get("effector") is not None and channel["effector"] not in drivable:
        raise ConfigError(
            f"{where}.effector' must be one of {', '.join(drivable)}, got {channel['effector']!r}"
        )
    if ":" not in channel["kind"]:
        _checked_pilot(
            f"task.channels.{name}",
            source,
            lambda: PilotSpec(channel["kind"], channel["params"], delay_from_config(channel["delay"])),
        )


def delay_from_config(cfg: Mapping[str, Any]) -> DelaySpec:
    """DelaySpec from a validated ``delay`` table."""
    return DelaySpec(cfg["kind"], cfg["tau"], cfg.get("order"), cfg["method"])


@dataclass(frozen=True)
class RunSpec:
    """A validated scenario configuration, with the aircraft's defaults applied.

    Build with :meth:`from_scenario` or :meth:`from_config`, which validate; the
    constructor does not.

    Parameters
    ----------
    config : Mapping
        The full (canonical) configuration: every key of the scenario schema, defaults
        resolved. Its hash is the run id.
    """

    config: Mapping[str, Any]

    @classmethod
    def from_scenario(
        cls,
        scenario: str,
        overrides: Iterable[str] = (),
        *,
        aircraft: str | None = None,
        pilot: str | None = None,
        delay: str | None = None,
        tau: float | None = None,
        duration: float | None = None,
    ) -> RunSpec:
        """Load ``scenario``, apply CLI-style overrides and validate.

        Parameters
        ----------
        scenario : str
            A scenario TOML path, or the name of a shipped scenario (``pitch_step``).
        overrides : iterable of str
            ``key.path=value`` overrides (TOML values), as ``--set`` takes them.
        aircraft : str, optional
            A catalogue aircraft name (``pitl aircraft``).
        pilot : str, optional
            A pilot kind (``P-TD``, ...) or a user class ``pkg.mod:Class``.
        delay : str, optional
            ``exact``, ``pade:N`` or ``none``.
        tau : float, optional
            The pilot's reaction delay in s.
        duration : float, optional
            The run's simulated duration in s.

        Returns
        -------
        RunSpec

        Raises
        ------
        pilots.errors.ConfigError
            A key, value or pilot parameter outside what is allowed (the message names it).
        """
        extra = list(overrides)
        if aircraft is not None:
            extra.insert(0, f'aircraft="{aircraft}"')
        if pilot is not None:
            extra.insert(0, f'pilot.kind="{pilot}"')
        if duration is not None:
            extra.append(f"duration_s={as_real_number(duration, 'duration')!r}")
        if tau is not None:
            extra.append(f"pilot.delay.tau={as_real_number(tau, 'tau')!r}")
        config = scenarios.load(scenario, extra)
        if delay is not None:
            parsed = DelaySpec.parse(
                delay, config["pilot"]["delay"]["tau"], config["pilot"]["delay"]["method"]
            )
            config["pilot"]["delay"].update(kind=parsed.kind, order=parsed.order)
        return cls.from_config(config, str(scenarios.resolve(scenario)))

    @classmethod
    def from_config(cls, config: Mapping[str, Any], source: str = "run config") -> RunSpec:
        """Validate ``config`` (schema and stated ranges), resolve defaults, check the pilots.

        Parameters
        ----------
        config : Mapping
            A scenario configuration (as a scenario TOML file holds it).
        source : str
            Where it came from, named in error messages.

        Returns
        -------
        RunSpec

        Raises
        ------
        pilots.errors.ConfigError
            A key, value or pilot parameter outside what is allowed (the message names it).
        """
        if not isinstance(config, Mapping):
            raise ConfigTypeError(f"{source}: a run config must be a mapping, got {config!r}")
        name = config.get("name", "")
        config = scenarios.validate_config(_with_human_input(config), source)
        if not name:
            raise ConfigError(f"{source}: missing key 'name' (it names the log files)")
        canonical: dict[str, Any] = _frozen(config)
        try:
            entry = catalogue.load(canonical["aircraft"])
        except ConfigError as exc:
            raise ConfigError(f"{source}: 'aircraft': {exc}") from None
        canonical["trim"] = canonical["trim"] or entry.default_trim
        try:
            entry.trim_point(canonical["trim"])
        except ConfigError as exc:
            raise ConfigError(f"{source}: 'trim': {exc}") from None
        pilot = canonical["pilot"]
        if not pilot["kind"]:
            pilot["kind"] = entry.pilot_kind
            pilot["params"] = {**entry.pilot_params, **pilot["params"]}
        if pilot["kind"] == HUMAN_KIND:  # a person has their own delay: the model's does not apply
            pilot["delay"].update(kind="none", order=None)
            from scenarios.devices import parse_device

            _checked_pilot("pilot.input.device", source, lambda: parse_device(pilot["input"]["device"]))
        spec = cls(canonical)
        _checked_pilot("pilot", source, spec.pilot_spec)  # kind and parameters in their ranges
        driven: dict[str, str] = {}
        for name, channel in (canonical["task"].get("channels") or {}).items():
            _check_channel(name, channel, source, canonical["task"])
            if channel.get("effector") is None:
                continue
            other = driven.setdefault(channel["effector"], name)
            if other != name:
                raise ConfigError(
                    f"{source}: 'task.channels.{name}.effector': {channel['effector']!r} is driven by "
                    f"channel {other!r} already"
                )
        if canonical["task"]["type"] == "glide_path":
            outer = canonical["task"]["outer_pilot"]
            _checked_pilot(
                "task.outer_pilot",
                source,
                lambda: PilotSpec(outer["kind"], outer["params"], delay_from_config(outer["delay"])),
            )
        return spec

    # -- derived views --------------------------------------------------------------
    @property
    def name(self) -> str:
        """Scenario name."""
        return self.config["name"]

    @property
    def dt(self) -> float:
        """JSBSim integration step (s)."""
        return 1.0 / self.config["rate_hz"]

    @property
    def pilot_dt(self) -> float:
        """Pilot sample time: a whole multiple of the JSBSim step."""
        return self.dt * self.config["pilot_divisor"]

    @property
    def aircraft(self) -> catalogue.Aircraft:
        """The catalogue entry of the run's aircraft."""
        return catalogue.load(self.config["aircraft"])

    @property
    def trim_point(self) -> catalogue.TrimPoint:
        """The aircraft's named trim point with the scenario's ``trim_overrides`` applied."""
        import dataclasses

        point = self.aircraft.trim_point(self.config["trim"])
        overrides = {k: v for k, v in self.config.get("trim_overrides", {}).items() if v is not None}
        return dataclasses.replace(point, **overrides)

    @property
    def delay(self) -> DelaySpec:
        """The pilot's reaction delay."""
        return delay_from_config(self.config["pilot"]["delay"])

    @property
    def is_custom_pilot(self) -> bool:
        """A user class ``package.module:ClassName`` instead of a built-in kind."""
        return ":" in self.config["pilot"]["kind"]

    @property
    def is_human_pilot(self) -> bool:
        """A person flies (``pilot.kind = "human"``, the device in ``pilot.input``)."""
        return self.config["pilot"]["kind"] == HUMAN_KIND

    def pilot_spec(self) -> PilotSpec | None:
        """The built-in pilot spec (None for a custom pilot class or a person)."""
        if self.is_custom_pilot or self.is_human_pilot:
            return None
        p = self.config["pilot"]
        return PilotSpec(p["kind"], p["params"], self.delay)

    def with_delay(self, delay: DelaySpec) -> RunSpec:
        """The same run with another pilot delay.

        Parameters
        ----------
        delay : pilots.DelaySpec
            The delay that replaces the spec's (kind, order, τ and hold method).
        """
        config = _frozen(self.config)
        config["pilot"]["delay"].update(
            kind=delay.kind, order=delay.order, tau=delay.tau, method=delay.method
        )
        return RunSpec(config)

    def to_dict(self) -> dict[str, Any]:
        """The canonical configuration (a plain JSON-able dict)."""
        return _frozen(self.config)

    def to_json(self) -> str:
        """Canonical JSON (sorted keys)."""
        return json.dumps(self.config, sort_keys=True, separators=(",", ":"))

    @property
    def run_id(self) -> str:
        """Stable id: the first 16 hex digits of the SHA-256 of the canonical JSON."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]
