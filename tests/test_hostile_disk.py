"""A full disk while writing plots and tables, and the JSBSim output folder: real tmpfs, real ENOSPC.

Each command that writes images or tables, run into a real tmpfs with a few pages left, ends in
one line naming the file it could not write (exit 2), and leaves no partial or empty file behind
(:mod:`sim.atomic_file`). A run whose aircraft writes nothing leaves no ``jsbsim/`` folder.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from sim.atomic_file import atomic_write
from sim.figures import new_figure, save_figure
from tests.conftest import mounted_tmpfs

PAGES_LEFT = 3
"""Free 4 KiB pages left on the disk: room for a small CSV, none for a PNG (20-40 KB)."""


@pytest.fixture
def tmpfs(tmp_path: Path) -> Iterator[Path]:
    """A real 400 KiB tmpfs (skipped where mounting is not allowed)."""
    yield from mounted_tmpfs(tmp_path / "disk", "400k")


def fill(disk: Path, pages_left: int = PAGES_LEFT) -> None:
    """Fill ``disk`` with a file, leaving ``pages_left`` pages free."""
    st = os.statvfs(disk)
    (disk / "filler").write_bytes(b"\0" * max(0, (st.f_bavail - pages_left) * st.f_frsize))
    assert os.statvfs(disk).f_bavail <= pages_left


def leftovers(folder: Path) -> list[Path]:
    """Partial or empty files under ``folder`` (the filler excepted)."""
    return [
        p
        for p in folder.rglob("*")
        if p.is_file() and p.name != "filler" and (".partial" in p.name or p.stat().st_size == 0)
    ]


def test_atomic_write_on_a_full_disk_names_the_file_and_keeps_the_old_one(tmpfs):
    target = tmpfs / "table.csv"
    target.write_text("old\n")
    fill(tmpfs, pages_left=0)
    with pytest.raises(OSError) as caught, atomic_write(target) as fh:
        fh.write("x" * 100_000)
    assert caught.value.filename == str(target) and caught.value.errno == 28
    assert target.read_text() == "old\n" and leftovers(tmpfs) == []


def test_atomic_write_interrupted_leaves_nothing(tmp_path):
    target = tmp_path / "table.csv"
    with pytest.raises(KeyboardInterrupt), atomic_write(target) as fh:
        fh.write("half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_save_figure_on_a_full_disk(tmpfs):
    fig = new_figure(figsize=(6, 4))
    fig.subplots().plot(range(100))
    fill(tmpfs)
    with pytest.raises(OSError) as caught:
        save_figure(fig, tmpfs / "plot.png")
    assert caught.value.filename == str(tmpfs / "plot.png")
    assert not (tmpfs / "plot.png").exists() and leftovers(tmpfs) == []


def test_save_figure_writes_a_png_named_by_its_suffix(tmp_path):
    fig = new_figure(figsize=(2, 2))
    path = save_figure(fig, tmp_path / "a.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and list(tmp_path.iterdir()) == [path]


@pytest.mark.jsbsim
def test_sweep_plots_on_a_full_disk_are_one_line_and_leave_no_partial_file(tmpfs, pitl):
    args = ("sweep", "pitch_step", "--orders", "1", "--taus", "0.3", "--duration", "0.3", "--workers", "1")
    out = tmpfs / "sw"
    first = pitl(*args, "--out", out)
    assert first.returncode == 0, first.stderr
    for png in out.glob("*.png"):
        png.unlink()
    fill(tmpfs)
    res = pitl(*args, "--out", out, "--resume")
    # a sweep not on a terminal writes a progress line before: the error is the last line
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("pitl: error:") and "No space left on device" in line
    assert str(out / "heatmap.png") in line
    assert leftovers(out) == [] and not list(out.glob("*.png"))
    assert (out / "summary.csv").stat().st_size > 0 and (out / "min_order.csv").stat().st_size > 0


@pytest.mark.parametrize(
    "args",
    [
        pytest.param(
            ("analyze", "--num", "10", "--den", "0.4", "1", "--param", "Kp=0.1", "--tau", "0.3"),
            marks=pytest.mark.jsbsim,  # analyze may linearise a scenario: counted as flying
        ),
        ("hq", "--num", "10", "--den", "0.4", "1", "0"),
    ],
    ids=["analyze", "hq"],
)
def test_plots_of_a_plant_on_a_full_disk(tmpfs, pitl, one_line_exit_2, args):
    out = tmpfs / "out"
    out.mkdir()
    fill(tmpfs)
    res = pitl(*args, "--out", out)
    line = one_line_exit_2(res, "No space left on device", str(out))
    assert ".partial" not in line and leftovers(out) == []


@pytest.mark.jsbsim
def test_no_empty_jsbsim_folder(tmp_path, pitl):
    quiet = pitl("run", "pitch_step", "--duration", "0.1", "--out", tmp_path / "quiet")
    assert quiet.returncode == 0, quiet.stderr
    assert sorted(p.name for p in (tmp_path / "quiet").iterdir()) == ["pitch_step_c172p_exact.mcap"]
    # the c172x declares a CSV output of its own: its folder is made, and holds that file
    chatty = pitl(
        "run", "pitch_step", "--aircraft", "c172x", "--duration", "0.1", "--out", tmp_path / "chatty"
    )
    assert chatty.returncode == 0, chatty.stderr
    written = [p.name for p in (tmp_path / "chatty" / "jsbsim").iterdir()]
    assert written == ["JSBout172B.csv"]


@pytest.mark.jsbsim
def test_review_on_a_full_disk_is_one_line_and_ends(tmpfs, pitl, one_line_exit_2, pitch_step_logs):
    # Rerun's own file sink never returned from its flush here (the command hung for good)
    fill(tmpfs)
    rrd = tmpfs / "review.rrd"
    res = pitl("review", pitch_step_logs, "-o", rrd, timeout=300)
    one_line_exit_2(res, str(rrd), "No space left on device")
    assert not rrd.exists() and leftovers(tmpfs) == []
