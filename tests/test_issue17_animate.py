"""Issue 17, ``uamqp animate`` on damaged trajectory files (W5, H1, U9, U10): time that runs
backwards, a wild timestamp, a cut-short file and an all-NaN file are one named error (file
and row), before any large allocation."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("meshcat", reason="the animation needs the viz extra")

from paper_paths import SHORT

from uamqp.cli import main  # noqa: E402
from uamqp.errors import ParameterError  # noqa: E402
from uamqp.reports.animate import (  # noqa: E402
    MAX_FRAMES,
    ResultsFolderError,
    animate_results,
    frame_indices,
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("anim")
    sc = d / "sc.yaml"
    sc.write_text(SHORT)
    assert main(["run", str(sc), "--out", str(d / "run"), "--quiet"]) == 0
    return d / "run"


def damaged(run_dir: Path, tmp_path: Path, edit) -> Path:
    d = tmp_path / "bad"
    d.mkdir()
    (d / "scenario.yaml").write_text((run_dir / "scenario.yaml").read_text())
    lines = (run_dir / "trajectory.csv").read_text().splitlines()
    (d / "trajectory.csv").write_text("\n".join(edit(lines)) + "\n")
    return d


def set_time(line: str, t: str) -> str:
    return ",".join([t] + line.split(",")[1:])


def error_of(d: Path, tmp_path: Path) -> str:
    with pytest.raises(ResultsFolderError) as info:
        animate_results(d, tmp_path / "a.html")
    assert str(d / "trajectory.csv") in str(info.value)
    assert not (tmp_path / "a.html").exists()
    return str(info.value)


def test_W5_time_that_runs_backwards_names_the_row(run_dir, tmp_path):
    def backwards(lines):
        lines[-1] = set_time(lines[-1], "-1.0")
        return lines
    d = damaged(run_dir, tmp_path, backwards)
    n = len((d / "trajectory.csv").read_text().splitlines())
    assert f"row {n}: t = -1 s does not come after" in error_of(d, tmp_path)


def test_H1_a_wild_timestamp_is_refused_without_allocating(run_dir, tmp_path):
    def wild(lines):
        lines[-1] = set_time(lines[-1], "3e7")
        return lines
    d = damaged(run_dir, tmp_path, wild)
    tracemalloc.start()
    msg = error_of(d, tmp_path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert "t = 3e+07 s makes the run" in msg and "at most 600 s" in msg
    assert peak < 200e6


def test_H1_frames_are_bounded_in_the_library_too():
    with pytest.raises(ParameterError, match=f"at most {MAX_FRAMES} frames"):
        frame_indices(np.array([0.0, 600.0]), 240.0)
    assert frame_indices(np.array([0.0, 600.0]), 30.0).size == 2


def test_U9_a_cut_short_file_names_the_row(run_dir, tmp_path):
    def cut(lines):
        return lines[:-1] + [lines[-1][: len(lines[-1]) // 2]]
    d = damaged(run_dir, tmp_path, cut)
    n = len((d / "trajectory.csv").read_text().splitlines())
    assert f"row {n} has" in error_of(d, tmp_path) and "cut short" in error_of(d, tmp_path)


def test_U10_an_all_nan_file_says_which_rows_and_columns(run_dir, tmp_path):
    def nan(lines):
        return [lines[0]] + [",".join([ln.split(",")[0]] + ["nan"] * (ln.count(",")))
                             for ln in lines[1:]]
    d = damaged(run_dir, tmp_path, nan)
    msg = error_of(d, tmp_path)
    assert "none of the 601 rows (rows 2-602)" in msg and "columns all NaN or inf: q1" in msg


def test_cli_says_it_in_one_line(run_dir, tmp_path, capsys):
    def backwards(lines):
        lines[2] = set_time(lines[2], "-5")
        return lines
    d = damaged(run_dir, tmp_path, backwards)
    assert main(["animate", str(d), "--out", str(tmp_path / "a.html")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "row 3: t = -5 s" in err[0]
