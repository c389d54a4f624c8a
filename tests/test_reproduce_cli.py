"""``uamqp reproduce`` leaves the checkout alone: its report and figures go under --out
(results/reproduction by default), the committed docs only with --docs; speed wording both
ways."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from uamqp.cli.main import main
from uamqp.reports.reproduction import speed_ratio

ROOT = Path(__file__).resolve().parents[1]
# a 1 s version of the paper's s6 line (the trajectory 5x shorter in time and in length, so
# the joint rates stay those of the paper's case, within their limits)
SHORT = (ROOT / "scenarios" / "paper" / "s6_egj_line.yaml").read_text().replace(
    "half_duration_s: 2.5\n  accel_time_s: 0.4", "half_duration_s: 0.5\n  accel_time_s: 0.1"
).replace("displacement_m: [0.10, 0.06]", "displacement_m: [0.02, 0.012]")


def _one_case(tmp_path: Path, monkeypatch) -> None:
    import uamqp.cli.reproduce as reproduce_cmd

    paper = tmp_path / "shipped" / "paper"
    paper.mkdir(parents=True)
    (paper / "s6_egj_line.yaml").write_text(SHORT)
    monkeypatch.setattr(reproduce_cmd, "shipped_dir", lambda: tmp_path / "shipped")


def _git_status() -> str:
    return subprocess.run(["git", "status", "--porcelain", "docs"], cwd=ROOT, text=True,
                          capture_output=True).stdout


@pytest.mark.slow
def test_default_report_goes_under_out_and_the_docs_stay(tmp_path, monkeypatch, capsys):
    assert "half_duration_s: 0.5" in SHORT and "[0.02, 0.012]" in SHORT
    _one_case(tmp_path, monkeypatch)
    before = _git_status()
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--paper-only", "--jobs", "1",
                 "--quiet"]) == 0
    assert (out / "report.md").is_file() and (out / "figures").is_dir()
    assert "s6_egj_line" in (out / "report.md").read_text()
    assert str(out.resolve()) in capsys.readouterr().out  # absolute paths printed
    assert _git_status() == before  # nothing in the checkout's docs/ changed


def test_doc_and_docs_together_are_refused(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--doc", str(tmp_path / "a.md"),
                 "--docs", "--quiet"]) == 2
    assert "--docs" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_docs_outside_a_checkout_is_refused(tmp_path, monkeypatch, capsys):
    import uamqp.cli.reproduce as reproduce_cmd

    monkeypatch.setattr(reproduce_cmd, "shipped_dir", lambda: tmp_path / "site" / "scenarios")
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--docs", "--quiet"]) == 2
    assert "checkout" in capsys.readouterr().err


@pytest.mark.parametrize("ref,ours,text", [(2.51, 0.129, "19x faster"), (3.0, 1.3, "2.3x faster"),
                                           (2.51, 3.28, "0.77x: slower"), (1.0, None, "-")])
def test_speed_wording_both_ways(ref, ours, text):
    assert speed_ratio(ref, ours) == text
