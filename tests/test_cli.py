"""The command line and the results-folder contract."""

import csv
import json

import pytest

from uamqp.cli import main
from uamqp.scenarios.shipped import shipped_dir

PAPER = shipped_dir() / "paper"

SHORT = """
name: short_egj_line
model: {n_joints: 3}
initial: {q_rad: [0.6, -1.7333]}
trajectory: {type: line, displacement_m: [0.02, 0.01], half_duration_s: 0.5,
             accel_time_s: 0.2}
method: {name: egj}
output: {plots: true, strobe_frames: 4}
"""


@pytest.fixture
def short_file(tmp_path):
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return p


def test_run_writes_the_results_folder(short_file, tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["run", str(short_file), "--out", str(out), "--quiet"]) == 0
    for name in ("trajectory.csv", "steps.csv", "summary.json", "scenario.yaml", "strobe.png",
                 "time_series.png"):
        assert (out / name).is_file(), name
    with open(out / "trajectory.csv") as fh:
        header = next(csv.reader(fh))
    assert header[:7] == ["t", "q1", "q2", "q3", "dq1", "dq2", "dq3"]
    for col in ("x", "y", "z", "qw", "pitch", "ee_x", "ee_z", "ee_des_x", "ee_des_z",
                "tau_y", "tau_reaction", "U1", "U2", "U3", "U4"):
        assert col in header
    s = json.loads((out / "summary.json").read_text())
    for key in ("max_ee_error_m", "max_base_dx_m", "max_base_dz_m", "max_base_phi_rad",
                "max_reaction_torque_Nm", "ik_time_s", "median_step_us", "versions",
                "machine", "scenario_digest"):
        assert key in s
    assert s["status"] == "completed"
    assert s["max_ee_error_m"] < 1e-4
    assert "max_ee_error_m" in capsys.readouterr().out


def test_run_with_method_override_and_unknown_method(short_file, tmp_path, capsys):
    assert main(["run", str(short_file), "--out", str(tmp_path / "g"), "--method", "gj",
                 "--quiet", "--no-plots"]) == 0
    assert json.loads((tmp_path / "g" / "summary.json").read_text())["method"] == "gj"
    assert main(["run", str(short_file), "--method", "magic", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "magic" in err and "egj" in err


def test_bad_scenario_is_a_clear_error_not_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SHORT.replace("method: {name: egj}", "method: {name: egj, tol: 1}"))
    assert main(["run", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "method.tol" in err


def test_singular_start_is_a_named_status(tmp_path):
    """An arm stretched straight down is singular for the EE Jacobian: the run stops with
    status 'singular' in summary.json instead of producing NaN."""
    p = tmp_path / "sing.yaml"
    p.write_text(SHORT.replace("q_rad: [0.6, -1.7333]", "q_rad: [0.0, 0.0, 0.0]").replace(
        "initial: {", "initial: {solve_last_for_balance: false, "))
    out = tmp_path / "s"
    assert main(["run", str(p), "--out", str(out), "--quiet", "--no-plots"]) == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "singular"


def test_version_names_the_distribution_and_backends(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("uamqp-ik ") and "pin " in out and "proxsuite " in out


def test_scenarios_lists_every_shipped_name_with_its_description(capsys):
    import json

    from uamqp.scenarios.shipped import shipped_names

    assert main(["scenarios", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == shipped_names()
    s6 = next(r for r in rows if r["name"] == "paper/s6_egj_line")
    assert s6["description"].startswith("Sec. 6.2")


def test_methods_gives_the_install_hint_of_a_missing_backend(capsys):
    assert main(["methods"]) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if ln.strip()}
    assert "pip install" in lines["qp-clarabel"] or "available" in lines["qp-clarabel"]
    assert lines["egj"].split()[1] == "available"


def test_ctrl_c_in_any_command_is_one_line_and_exit_130(monkeypatch, capsys):
    import uamqp.cli.methods as methods_cmd

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(methods_cmd, "cmd_methods", interrupted)
    assert main(["methods"]) == 130
    err = capsys.readouterr().err
    assert err == "uamqp: interrupted\n"  # one line, no traceback


# -- errors first, imports later: a bad input is answered before the pipeline is imported ------
HEAVY = ("pinocchio", "matplotlib", "proxsuite", "osqp", "daqp", "quadprog", "qpsolvers",
         "scipy")
"""The modules a bad input must not wait for (each takes from 0.1 s to seconds)."""

PROBE = f"""
import json, sys
from uamqp.cli import main
rc = main(json.loads(sys.argv[1]))
print(json.dumps({{"rc": rc, "loaded": [m for m in {HEAVY!r} if m in sys.modules]}}))
"""


def _probe(argv, cwd):
    """(exit code, heavy modules imported, stderr) of ``uamqp ARGV`` in a fresh interpreter."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(root)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    p = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv)], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=120)
    out = json.loads(p.stdout.strip().splitlines()[-1])
    return out["rc"], out["loaded"], p.stderr


BAD_INPUTS = {
    "run: scenario name typo": (["run", "paper/s6_egj_lin"], "did you mean paper/s6_egj_line"),
    "run: unknown method": (["run", "paper/s6_egj_line", "--method", "egjj"], "did you mean"),
    "run: schema error": (["run", "{bad}", "--out", "x"], "method.tol"),
    "compare: scenario name typo": (["compare", "paper/s6_egj_lin", "--methods", "egj"],
                                    "did you mean"),
    "compare: unknown method": (["compare", "paper/s6_egj_line", "--methods", "egj,gjj"],
                                "did you mean 'gj'"),
    "compare: method not installed": (["compare", "paper/s6_egj_line", "--methods",
                                       "egj,qp-gurobi"], "pip install gurobipy"),
    "bench: scenario name typo": (["bench", "paper/s6_egj_lin"], "did you mean"),
    "bench: unknown method": (["bench", "paper/s6_egj_line", "--methods", "qp-osq"],
                              "did you mean 'qp-osqp'"),
    "bench: method not installed": (["bench", "paper/s6_egj_line", "--methods",
                                     "qp-gurobi:max_iter=5"], "pip install gurobipy"),
    "bench: bad option": (["bench", "--repeats", "0"], "--repeats"),
    "bench: two report paths": (["bench", "--doc", "b.md", "--docs"], "--docs"),
    "spatial: bad option": (["spatial", "--jobs", "0"], "--jobs"),
    "spatial: two report paths": (["spatial", "--doc", "s.md", "--docs"], "--docs"),
    "spatial: a page without the markers": (["spatial", "--doc", "{bad}"],
                                            "<!-- spatial-results:begin -->"),
    "reproduce: bad option": (["reproduce", "--jobs", "0"], "--jobs"),
    "reproduce: two report paths": (["reproduce", "--doc", "r.md", "--docs"], "--docs"),
    "animate: bad option": (["animate", ".", "--fps", "0"], "--fps"),
    "sweep: sweep name typo": (["sweep", "sweeps/paper_line_payloa"], "no shipped sweep"),
    "sweep: bad option": (["sweep", "sweeps/paper_line_payload", "--jobs", "0"], "--jobs"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_a_bad_input_is_answered_before_the_pipeline_is_imported(case, tmp_path):
    """Exit 2 with one ``uamqp: error`` line, and none of Pinocchio, the QP backends,
    SciPy or matplotlib imported (so the answer comes in about the time of ``--help``)."""
    argv, expected = BAD_INPUTS[case]
    bad = tmp_path / "bad.yaml"
    bad.write_text(SHORT.replace("method: {name: egj}", "method: {name: egj, tol: 1}"))
    argv = [str(bad) if a == "{bad}" else a for a in argv]
    rc, loaded, err = _probe(argv, tmp_path)
    assert rc == 2, err
    assert expected in err and err.startswith("uamqp: error: "), err
    assert loaded == [], f"{case}: imported {loaded} before answering"


def test_compare_refuses_a_method_not_installed_before_any_runs(tmp_path):
    """``compare`` with an uninstalled method exits 2 with its install command and writes
    nothing: the installed ones are not run first."""
    out = tmp_path / "cmp"
    rc, loaded, err = _probe(["compare", "paper/s6_egj_line", "--methods", "egj,qp-gurobi",
                              "--out", str(out)], tmp_path)
    assert rc == 2 and "qp-gurobi" in err and not out.exists()


def test_method_names_match_the_registry():
    """The solver-free name table (what the CLI checks) is the registry's list of names,
    with the same install hints."""
    from uamqp.core.baselines import PEERS_HINT
    from uamqp.method_names import METHOD_NAMES
    from uamqp.method_names import PEERS_HINT as NAMES_PEERS_HINT
    from uamqp.methods import METHODS, install_hint

    assert list(METHOD_NAMES) == list(METHODS)
    assert all(install_hint(n) == METHOD_NAMES[n].hint for n in METHODS)
    assert NAMES_PEERS_HINT == PEERS_HINT


def test_the_scenario_schema_imports_no_pinocchio(tmp_path):
    """A scenario file's schema errors (keys, types, ranges) are found without Pinocchio;
    only a schema-valid file goes on to the library checks (robot built, start solved)."""
    import subprocess
    import sys

    bad = tmp_path / "bad.yaml"
    bad.write_text(SHORT.replace("half_duration_s: 0.5", "half_duration_s: -1"))
    code = ("import sys, pathlib\nfrom uamqp.scenarios.loader import load_scenario\n"
            "from uamqp.errors import ScenarioError\n"
            f"try:\n    load_scenario(pathlib.Path({str(bad)!r}))\n"
            "except ScenarioError as e:\n    print('ERR', str(e).splitlines()[1])\n"
            "print('pinocchio' in sys.modules, 'scipy' in sys.modules)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    lines = p.stdout.strip().splitlines()
    assert lines[0].startswith("ERR") and "half_duration_s" in lines[0], p.stdout + p.stderr
    assert lines[-1] == "False False"


# -- logging: the library logs, the command line configures it --------------------------------
def test_library_messages_go_through_logging_and_the_cli_configures_it(capsys):
    """A library warning reaches stderr as one ``uamqp:`` line under the CLI's default
    configuration, is hidden by ``-q``, and the library itself never prints: no ``print(``
    outside the command line (the progress bars write to stderr by design)."""
    import logging
    import re
    from pathlib import Path

    from uamqp.cli.main import configure_logging

    log = logging.getLogger("uamqp.reports.output")
    try:
        configure_logging(0)
        log.warning("restored X")
        log.info("an info line")
        assert capsys.readouterr().err == "uamqp: restored X\n"
        configure_logging(-1)
        log.warning("hidden")
        assert capsys.readouterr().err == ""
        configure_logging(2)
        log.debug("a debug line")
        assert capsys.readouterr().err == "uamqp: a debug line\n"
    finally:
        configure_logging(0)
    pkg = Path(__file__).resolve().parent.parent / "uamqp"
    printing = [str(p.relative_to(pkg)) for p in pkg.rglob("*.py")
                if p.parent.name != "cli" and re.search(r"(?<![\w.])print\(", p.read_text())]
    assert printing == [], f"library modules that print instead of logging: {printing}"


def test_cli_quiet_and_verbose_flags_parse():
    from uamqp.cli.main import build_parser

    a = build_parser().parse_args(["-vv", "methods"])
    assert a.log_verbose == 2 and not a.log_quiet
    a = build_parser().parse_args(["-q", "run", "x", "--quiet"])
    assert a.log_quiet and a.quiet
