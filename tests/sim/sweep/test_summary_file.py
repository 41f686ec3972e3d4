"""``summary.csv`` byte by byte (sim.sweep.summary) and what the sweep's outputs read from it.

The files are written here by hand, as a killed writer or a person would leave them, and read
back through ``read_rows``: what is kept, what is cut off (the file's bytes after the read),
what is refused and with which words. The writer's rows are read with the csv module.
"""

from __future__ import annotations

import csv
import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from pilots.errors import SweepError
from sim.engine.metrics import deviation
from sim.sweep import summary
from sim.sweep.summary import TAIL_COLUMNS, DuplicateRowWarning, SummaryWriter, columns, read_rows

HEADER = "run_id,delay,order,tau,status\n"


def write(tmp_path, text: str):
    path = tmp_path / "summary.csv"
    path.write_bytes(text.encode())
    return path


def test_the_grid_keys_sit_between_the_run_and_its_outcome():
    cols = columns(["pilot.params.Kp", "trim.speed"])
    assert cols[:6] == ["run_id", "delay", "order", "tau", "pilot.params.Kp", "trim.speed"]
    assert (
        cols[6] == "status" and cols[-1] == "metrics" and len(cols) == len(set(cols)) == 6 + len(TAIL_COLUMNS)
    )
    # every figure deviation() gives a run has its column, as has the run's log and baseline
    empty = SimpleNamespace(signals=dict.fromkeys(("time", "theta", "elevator_cmd"), np.zeros(0)))
    dev = deviation(empty, empty)
    assert set(dev) | {"reason", "baseline_id", "log", "elapsed_s"} <= set(cols)


def test_absent_file_and_a_folder(tmp_path):
    assert read_rows(tmp_path / "none.csv") == (None, [])
    (tmp_path / "summary.csv").mkdir()
    with pytest.raises(SweepError, match=r"summary\.csv: not a regular file; remove it or use another --out"):
        read_rows(tmp_path / "summary.csv")


@pytest.mark.parametrize(
    "tail",
    [
        "c,pade:2,2,0.3,completed",  # no newline: the writer was killed mid-line
        "c,pade:2,2,0.3\n",  # a field short
        "c,pade:2,2,0.3,completed,extra\n",  # a field too many
        ",pade:2,2,0.3,completed\n",  # no run id
        "c,pade:2,2,0.3,\n",  # no status
        'c,pade:2,2,0.3,"compl\n',  # an open quote: not CSV
    ],
)
def test_a_torn_last_row_is_cut_off_and_its_run_flies_again(tmp_path, tail):
    body = HEADER + "a,exact,,0.3,completed\nb,pade:1,1,0.3,diverged\n"
    path = write(tmp_path, body + tail)
    header, rows = read_rows(path)
    assert header == HEADER.strip().split(",")
    assert [(r["run_id"], r["status"]) for r in rows] == [("a", "completed"), ("b", "diverged")]
    assert path.read_bytes() == body.encode()  # truncated just before the torn row


def test_a_row_with_a_newline_in_a_quoted_field_is_one_row(tmp_path):
    body = HEADER + 'a,exact,,0.3,completed\nb,pade:1,1,0.3,"diverged\nat 3 s"\n'
    path = write(tmp_path, body + "c,pade:2,2,0.3")  # and a torn tail after it
    _, rows = read_rows(path)
    assert [r["status"] for r in rows] == ["completed", "diverged\nat 3 s"]
    assert path.read_bytes() == body.encode()


def test_a_torn_header_leaves_an_empty_file(tmp_path):
    path = write(tmp_path, "run_id,delay,ord")
    assert read_rows(path) == (None, [])
    assert path.read_bytes() == b""
    path = write(tmp_path, 'run_id,"delay\n')  # a header that is not CSV, with its newline
    assert read_rows(path) == (None, [])
    assert path.read_bytes() == b""


def test_a_header_alone_and_one_torn_row(tmp_path):
    path = write(tmp_path, HEADER)
    assert read_rows(path) == (HEADER.strip().split(","), [])
    path = write(tmp_path, HEADER + "a,exact,,0.3")  # the one row torn: the header stays
    assert read_rows(path) == (HEADER.strip().split(","), [])
    assert path.read_bytes() == HEADER.encode()


def test_a_malformed_row_before_the_last_names_its_row_and_field_counts(tmp_path):
    path = write(tmp_path, HEADER + "a,exact,,0.3,completed\nb,pade:1\nc,pade:2,2,0.3,completed\n")
    with pytest.raises(
        SweepError, match=r"summary\.csv: row 3 is malformed \(2 fields, expected 5\); repair"
    ):
        read_rows(path)
    path = write(tmp_path, HEADER + ",exact,,0.3,completed\nc,pade:2,2,0.3,completed\n")
    with pytest.raises(SweepError, match=r"row 2 is malformed \(5 fields, expected 5\)"):  # no run id
        read_rows(path)
    assert path.read_bytes().endswith(b"c,pade:2,2,0.3,completed\n")  # not truncated


def test_a_file_without_run_id_or_status_columns_is_read_row_by_row(tmp_path):
    # not a sweep's header: every row lacks a run id and a status, so only the last is torn
    path = write(tmp_path, "a,b\n1,2\n3,4\n")
    with pytest.raises(SweepError, match="row 2 is malformed"):
        read_rows(path)


def test_a_run_written_twice_is_read_from_its_first_row_with_one_warning(tmp_path):
    path = write(
        tmp_path,
        HEADER
        + "a,exact,,0.3,completed\nb,pade:1,1,0.3,diverged\nb,pade:1,1,0.3,completed\n"
        + "a,exact,,0.3,error\nc,pade:2,2,0.3,completed\nb,pade:1,1,0.3,crashed\n",
    )
    with pytest.warns(DuplicateRowWarning) as caught:
        _, rows = read_rows(path)
    assert [(r["run_id"], r["status"]) for r in rows] == [
        ("a", "completed"),
        ("b", "diverged"),
        ("c", "completed"),
    ]
    (warning,) = caught
    assert str(warning.message) == (
        f"{path}: 3 duplicate row(s) dropped, of 2 run id(s) written more than once (e.g. a); "
        "the first row of each run is kept"
    )
    assert warning.filename == summary.__file__


def test_the_writer_writes_complete_csv_rows(tmp_path):
    path = tmp_path / "summary.csv"
    header = columns(["k"])
    w = SummaryWriter(path, header, sync_every_s=1e9)
    w.append(
        {
            "run_id": "a",
            "delay": "pade:2",
            "order": 2,
            "tau": 0.3,
            "k": "x,y",
            "status": "completed",
            "reason": 'said "ok"',
            "max_abs_dtheta_deg": None,
            "metrics": {"b": 1, "a": [0.5]},
            "junk": 9,
        }
    )
    w.append({"run_id": "b", "status": "error"})  # metrics absent: {}
    w.close()
    with open(path, newline="") as f:
        got = list(csv.reader(f))
    assert got[0] == header
    first = dict(zip(header, got[1], strict=True))
    assert first["k"] == "x,y" and first["reason"] == 'said "ok"' and first["max_abs_dtheta_deg"] == ""
    assert first["metrics"] == '{"a": [0.5], "b": 1}'  # sorted keys
    assert json.loads(first["metrics"]) == {"a": [0.5], "b": 1} and first["order"] == "2"
    assert dict(zip(header, got[2], strict=True))["metrics"] == "{}"
    assert len(got) == 3
    w = SummaryWriter(path, header)  # an existing file gets no second header
    w.append({"run_id": "c", "status": "completed"})
    w.close()
    assert [r[0] for r in csv.reader(open(path, newline=""))] == ["run_id", "a", "b", "c"]


def test_the_writer_fsyncs_at_most_every_sync_every_s(tmp_path, monkeypatch):
    synced: list[int] = []
    real = os.fsync
    monkeypatch.setattr(summary.os, "fsync", lambda fd: (synced.append(fd), real(fd))[1])
    rare = SummaryWriter(tmp_path / "rare.csv", columns([]), sync_every_s=1e9)
    assert len(synced) == 1  # the header, at once
    for i in range(5):
        rare.append({"run_id": str(i), "status": "completed"})
    assert len(synced) == 1
    rare.sync()
    assert len(synced) == 2
    rare.close()
    assert len(synced) == 3
    synced.clear()
    every = SummaryWriter(tmp_path / "every.csv", columns([]), sync_every_s=0.0)
    for i in range(3):
        every.append({"run_id": str(i), "status": "completed"})
    every.close()
    assert len(synced) == 1 + 1 + 3 + 1  # the header's write and its sync, each row, the close


def test_bytes_that_are_not_utf8_are_read_as_replacement_characters(tmp_path):
    body = HEADER.encode() + b"a,exact,,0.3,completed\nb,pade:1,1,0.3,div\xe9rged\n"
    path = tmp_path / "summary.csv"
    path.write_bytes(body + b"c,pade:2")  # torn: read row by row
    _, rows = read_rows(path)
    assert rows[1]["status"] == "div\ufffdrged" and path.read_bytes() == body
    path.write_bytes(body)  # whole
    assert read_rows(path)[1][1]["status"] == "div\ufffdrged"


def test_a_file_that_is_read_whole_is_not_written(tmp_path):
    path = write(tmp_path, HEADER + "a,exact,,0.3,completed\n")
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    read_rows(path)
    assert path.stat().st_mtime_ns == 1_000_000_000  # no truncate (which would stamp it)


def test_one_complete_malformed_row_after_the_header_is_cut_off(tmp_path):
    path = write(tmp_path, HEADER + "a,exact\n")
    assert read_rows(path) == (HEADER.strip().split(","), [])
    assert path.read_bytes() == HEADER.encode()


def test_a_header_of_another_program_is_kept_and_not_written(tmp_path):
    path = write(tmp_path, "a,b\n")  # no run_id, status: read line by line, nothing to cut
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    assert read_rows(path) == (["a", "b"], [])
    assert path.read_bytes() == b"a,b\n" and path.stat().st_mtime_ns == 1_000_000_000


def test_duplicates_in_a_file_with_a_torn_tail_are_warned_with_its_name(tmp_path):
    path = write(tmp_path, HEADER + "a,exact,,0.3,completed\na,exact,,0.3,error\nb,pa")
    with pytest.warns(DuplicateRowWarning, match=r"^" + str(path).replace(".", r"\.") + ": 1 duplicate row"):
        _, rows = read_rows(path)
    assert [r["status"] for r in rows] == ["completed"]


def test_rows_end_in_a_newline_and_the_file_is_not_executable(tmp_path):
    path = tmp_path / "summary.csv"
    umask = os.umask(0o022)
    try:
        w = SummaryWriter(path, columns([]))
    finally:
        os.umask(umask)
    w.append({"run_id": "a", "status": "completed"})
    w.close()
    assert w.path == path
    assert path.stat().st_mode & 0o777 == 0o644
    data = path.read_bytes()
    assert b"\r" not in data and data.count(b"\n") == 2 and data.endswith(b"\n")


def test_a_write_fsyncs_once_sync_every_s_has_passed_since_the_last(tmp_path, monkeypatch):
    # "a write fsyncs the file when at least this long has passed since the last fsync"
    now = [1000.0]
    monkeypatch.setattr(summary.time, "monotonic", lambda: now[0])
    synced: list[float] = []
    real = os.fsync
    monkeypatch.setattr(summary.os, "fsync", lambda fd: (synced.append(now[0]), real(fd))[1])
    w = SummaryWriter(tmp_path / "summary.csv", columns([]), sync_every_s=0.5)
    synced.clear()  # the header's (the last fsync at 1000.0)
    now[0] = 1000.25
    w.append({"run_id": "a", "status": "completed"})
    assert synced == []  # 0.25 s since the last
    now[0] = 1000.5
    w.append({"run_id": "b", "status": "completed"})
    assert synced == [1000.5]  # 0.5 s: the tie fsyncs
    now[0] = 1000.75
    w.append({"run_id": "c", "status": "completed"})
    assert synced == [1000.5]
    w.close()
