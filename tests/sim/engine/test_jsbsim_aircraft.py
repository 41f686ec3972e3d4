"""The JSBSim adapter with real JSBSim: quiet, sandboxed, checked, trimmed."""

import subprocess
import sys
import textwrap

import pytest

import aircraft as catalogue
from pilots.errors import PropertyError, TrimError
from sim.engine.jsbsim_aircraft import InitialCondition, JSBSimAircraft

pytestmark = pytest.mark.jsbsim


def trimmed(name, point, out):
    entry = catalogue.load(name)
    tp = entry.trim_point(point)
    ac = JSBSimAircraft(entry.model, out, 1 / 120)
    ac.set_initial_condition(
        InitialCondition(
            37.6, -122.4, 0.0, tp.altitude_ft, tp.speed_kts, tp.gamma_deg, 280.0, tp.flaps, tp.gear
        )
    )
    ac.trim(point)
    return ac, tp


@pytest.mark.parametrize("name", catalogue.names())
@pytest.mark.parametrize("point", ["cruise", "approach"])
def test_every_catalogue_aircraft_trims_and_holds(name, point, tmp_path):
    ac, tp = trimmed(name, point, tmp_path)
    theta0 = ac.get("attitude/theta-deg")
    for _ in range(240):
        ac.step()
    assert ac.get("velocities/vc-kts") == pytest.approx(tp.speed_kts, abs=2.0)
    assert abs(ac.get("attitude/theta-deg") - theta0) < 1.0
    assert abs(ac.get("velocities/q-rad_sec")) < 0.01


def test_property_typos_are_errors_not_new_properties(tmp_path):
    ac, _ = trimmed("c172p", "cruise", tmp_path)
    with pytest.raises(PropertyError, match="has no property 'attitude/theta-degs'"):
        ac.get("attitude/theta-degs")
    with pytest.raises(PropertyError, match="fcs/elevator-cmd-nrom"):
        ac.set("fcs/elevator-cmd-nrom", 0.1)
    assert not ac.has("fcs/elevator-cmd-nrom")
    with pytest.raises(PropertyError, match="read-only"):
        ac.set("attitude/theta-deg", 3.0)


def test_untrimmable_point_raises_naming_aircraft_and_point(tmp_path):
    ac = JSBSimAircraft("c172p", tmp_path, 1 / 120)
    ac.set_initial_condition(InitialCondition(37.6, -122.4, 0.0, 3000.0, 25.0, 0.0, 280.0))
    with pytest.raises(TrimError, match="'c172p' cannot be trimmed at slow point"):
        ac.trim("slow point")


def test_737_opens_no_socket_and_files_stay_in_output_folder(tmp_path):
    """In a fresh process (clean cwd): nothing printed, no socket, no stray file."""
    script = textwrap.dedent(f"""
        import os, socket
        from sim.engine.jsbsim_aircraft import JSBSimAircraft, InitialCondition
        ac = JSBSimAircraft("737", {str(tmp_path / "out")!r}, 1/120)
        ac.set_initial_condition(InitialCondition(37.6, -122.4, 0, 15000, 280, 0, 280))
        ac.trim("cruise")
        for _ in range(120):
            ac.step()
        def link(fd):
            try:
                return os.readlink('/proc/self/fd/' + fd)
            except OSError:
                return ''
        socks = [f for f in os.listdir('/proc/self/fd') if link(f).startswith('socket:')]
        s = socket.socket(); s.bind(("0.0.0.0", 5137)); s.close()   # JSBSim did not take its port
        g = JSBSimAircraft("global5000", {str(tmp_path / "out")!r}, 1/120)
        g.set_initial_condition(InitialCondition(37.6, -122.4, 0, 15000, 280, 0, 280))
        g.trim("cruise")
        for _ in range(120):
            g.step()
        print(len(socks))
    """)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    out = subprocess.run([sys.executable, "-c", script], cwd=cwd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "0" and out.stderr == ""
    assert list(cwd.iterdir()) == []
    # global5000 writes its CSV (the 737 writes nothing), but only inside the output folder
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["global5000.csv"]
