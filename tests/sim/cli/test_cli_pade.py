"""`pitl pade`: in this process through ``sim.cli.main`` (the ``pitl_main`` fixture), and once
through the installed console script, whose exit code and output must be ``main``'s."""

import json

import numpy as np
import pytest

from pilots import scaled_poles


def test_json_poles_are_accurate(pitl_main):
    out = pitl_main("pade", "--tau", "0.7", "--order", "150", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["tau"] == 0.7 and data["order"] == 150
    poles = np.array([complex(re, im) for re, im in data["poles"]])
    np.testing.assert_allclose(np.sort_complex(poles * 0.7), np.sort_complex(scaled_poles(150)), rtol=1e-14)
    assert data["allpass"]["max_abs_magnitude_minus_one"] < 1e-12
    assert data["accurate_band"]["omega_max_rad_s"] > 100


def test_text_output_with_dt(pitl_main):
    out = pitl_main("pade", "--tau", "0.5", "--order", "3", "--dt", "0.01")
    assert out.returncode == 0
    assert "error < 1e-09 for 0 <= ω <=" in out.stdout
    assert "spectral radius" in out.stdout
    assert out.stdout.count("\n") > 5


@pytest.mark.parametrize(
    "args, shown",
    [
        (["--tau", "0.5", "--order", "0"], "got 0"),
        (["--tau", "0.5", "--order", "501"], "got 501"),
        (["--tau", "0.5", "--order", "2.5"], "'2.5'"),
        (["--tau", "-1", "--order", "2"], "got -1"),
        (["--tau", "nan", "--order", "2"], "got nan"),
        (["--tau", "0.5", "--order", "2", "--dt", "0"], "dt must be"),
        (["--order", "2"], "--tau"),
    ],
)
def test_bad_input_is_one_line_exit_2(pitl_main, args, shown):
    out = pitl_main("pade", *args)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and shown in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_the_console_script_exits_with_mains_code_and_output(pitl, pitl_main):
    args = ("pade", "--tau", "0.5", "--order", "0")
    process, in_process = pitl(*args), pitl_main(*args)
    assert process.returncode == in_process.returncode == 2
    assert process.stdout == in_process.stdout == ""
    assert process.stderr == in_process.stderr
    assert process.stderr.startswith("pitl: error: ") and process.stderr.count("\n") == 1
