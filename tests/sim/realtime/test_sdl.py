"""A joystick flight without hardware: SDL2's virtual joystick (SDL_JoystickAttachVirtual).

The test attaches a virtual joystick in this process (SDL devices are per process), sets its
axis, flies, and checks the logged pilot output against the axis value through the mapping's
closed form; a second flight detaches the joystick mid-run (unplugged) and must end
``interrupted`` with a finished log.
"""

from __future__ import annotations

import os
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import wait_for_log

from pilots.errors import ConfigError
from sim.engine.spec import RunSpec
from sim.logs.run_log import load_run
from sim.realtime.devices import list_sticks, open_device
from sim.realtime.session import fly

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import sdl2  # pysdl2, a dependency (sim.realtime.devices): a missing one fails


@pytest.fixture
def virtual_stick():
    """A virtual 6-axis joystick as SDL's device 0, in an SDL started and shut down per test.

    SDL is started through the code's own path (``list_sticks``: its hints, then its
    subsystems), as a flight starts it, whichever test runs first; afterwards the joystick and
    game-controller subsystems are shut down whole (every reference the code took too), which
    detaches any virtual joystick left, so no test sees another's devices or SDL state.
    """
    list_sticks()
    index = sdl2.SDL_JoystickAttachVirtual(sdl2.SDL_JOYSTICK_TYPE_GAMECONTROLLER, 6, 4, 0)
    # pysdl2-dll (a dependency) ships SDL >= 2.0.14, which has virtual joysticks everywhere
    assert index >= 0, f"SDL could not attach a virtual joystick: {sdl2.SDL_GetError().decode()}"
    handle = sdl2.SDL_JoystickOpen(index)
    assert handle, f"SDL could not open its virtual joystick: {sdl2.SDL_GetError().decode()}"
    state = {"attached": True}

    def detach() -> None:
        if state["attached"]:
            sdl2.SDL_JoystickDetachVirtual(index)
            state["attached"] = False

    yield handle, detach
    sdl2.SDL_JoystickClose(handle)
    detach()
    subsystems = sdl2.SDL_INIT_JOYSTICK | sdl2.SDL_INIT_GAMECONTROLLER
    for _ in range(10_000):  # SDL counts every SDL_InitSubSystem; one quit undoes one
        if not sdl2.SDL_WasInit(subsystems):
            break
        sdl2.SDL_QuitSubSystem(subsystems)
    assert not sdl2.SDL_WasInit(subsystems), "SDL's joystick subsystem would not shut down"


def stick_spec(duration: float, device: str = "joystick:0", **mapping) -> RunSpec:
    extra = ['pilot.kind="human"', f'pilot.input.device="{device}"']
    extra += [f"pilot.input.{k}={v}" for k, v in mapping.items()]
    return RunSpec.from_scenario("pitch_sum_of_sines", extra, duration=duration)


@pytest.mark.jsbsim
def test_virtual_joystick_axis_is_the_pilot_output(tmp_path: Path, virtual_stick) -> None:
    handle, _ = virtual_stick
    assert sdl2.SDL_JoystickSetVirtualAxis(handle, 1, 16384) == 0  # half back: nose up
    assert any("Virtual" in line for line in list_sticks())
    result = fly(stick_spec(0.5, deadzone=0.1, stick_gain=0.8), tmp_path)
    assert result.status == "completed", result.reason
    raw = 16384 / 32767
    want = 0.8 * (raw - 0.1) / 0.9
    log = load_run(result.log_path)
    np.testing.assert_allclose(log.signals["pilot_output"], want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.signals["pilot_state_0"], raw, atol=1e-12)
    # c172p: + elevator is nose down, so the command is trim - stick, every step
    trim = log.signals["elevator_cmd"] + log.signals["pilot_output"]
    np.testing.assert_allclose(trim, trim[0], atol=1e-12)


@pytest.mark.jsbsim
def test_gamepad_and_unknown_axis(virtual_stick) -> None:
    handle, _ = virtual_stick
    sdl2.SDL_JoystickSetVirtualAxis(handle, 3, -32768)
    pad = open_device("gamepad:0", axis=3)  # right stick y of SDL's game-controller numbering
    try:
        assert pad.read(0.0) == -1.0
    finally:
        pad.close()
    with pytest.raises(ConfigError, match=r"--axis must be 0\.\.5"):
        open_device("joystick:0", axis=9)
    with pytest.raises(ConfigError, match=r"no such joystick; devices found: 0: Virtual"):
        open_device("joystick:4")


@pytest.mark.jsbsim
def test_unplugged_joystick_ends_the_run_interrupted_with_a_finished_log(
    tmp_path: Path, virtual_stick
) -> None:
    handle, detach = virtual_stick
    sdl2.SDL_JoystickSetVirtualAxis(handle, 1, 8000)
    log_path = tmp_path / "pitch_sum_of_sines_c172p_human.mcap"

    failed: list[BaseException] = []

    def unplug_once_flying() -> None:
        # the person pulls the cable once the log shows 0.3 s of flight: never before the run
        # has opened the stick (a fixed timer did that on a cold first flight: "no such joystick")
        try:
            wait_for_log(log_path, lambda log: log.signals["time"][-1] >= 0.3, limit_s=30.0)
        except BaseException as exc:  # shown by the test, not lost in the thread
            failed.append(exc)
        finally:
            detach()

    unplug = threading.Thread(target=unplug_once_flying, daemon=True)
    unplug.start()
    t0 = time.perf_counter()
    result = fly(stick_spec(20.0), tmp_path)
    unplug.join(timeout=60)
    assert not failed, failed[0]
    assert time.perf_counter() - t0 < 10.0
    assert result.status == "interrupted" and "unplugged" in result.reason, result.reason
    log = load_run(result.log_path)
    assert log.complete and log.status == "interrupted" and "unplugged" in log.reason
    assert 0.3 <= log.t_end < 5.0
