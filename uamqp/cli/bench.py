"""``uamqp bench``: time the IK step and the whole loop of every method, placo's compiled
step as the reference line, and the validation simulator."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from uamqp.cli.cli_args import check_int, parse_methods
from uamqp.methods import check_method_options, known_method_names, options_for
from uamqp.reports.bench import check_conditions, parse_method_spec, run_bench, write_report
from uamqp.reports.output import check_output_file, check_output_folder
from uamqp.robot.library import robots_available
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import resolve_scenario, shipped_files


def default_scenarios() -> list[Path]:
    """The shipped scenarios/paper/*.yaml, scenarios/qp/*.yaml, then scenarios/spatial/*.yaml
    (those needing the optional robots wheel only when it is installed)."""
    spatial = [p for p in shipped_files("spatial")
               if robots_available() or "example_robot" not in p.read_text(encoding="utf-8")]
    return shipped_files("paper") + shipped_files("qp") + spatial


def _check_specs(methods: list[str], scenarios: list) -> None:
    """Every ``name:key=value`` spec's options against its method, on every scenario."""
    for spec in methods:
        name, overrides = parse_method_spec(spec)
        for sc in scenarios:
            own = options_for(name, sc.method.name, sc.method.options)
            check_method_options(name, {**own, **overrides}, sc.n_joints)


def cmd_bench(args: argparse.Namespace) -> int:
    check_int("--repeats", args.repeats, 1)
    check_int("--warmup", args.warmup, 0)
    check_conditions(args.pin_cpu, args.gc_off, args.compare_conditions, args.placo_python)
    paths = [resolve_scenario(p) for p in args.scenarios] or default_scenarios()
    scenarios = [load_scenario(p, methods=known_method_names()) for p in paths]
    methods = (parse_methods(args.methods, known_method_names()) if args.methods is not None
               else None)
    _check_specs(methods or [], scenarios)
    out = check_output_folder(Path(args.out), "bench")
    doc = check_output_file(Path(args.doc)) if args.doc else None
    plot = check_output_file(Path(args.plot) if args.plot else out / "bench_step_times.png")
    log = None if args.quiet else (lambda s: (sys.stderr.write(s + "\n"), sys.stderr.flush()))
    report = run_bench(scenarios, methods=methods, repeats=args.repeats, warmup=args.warmup,
                       validation=not args.no_validation, pin_cpu=args.pin_cpu,
                       gc_off=args.gc_off, compare_conditions=args.compare_conditions,
                       placo=not args.no_placo, placo_python=args.placo_python, log=log)
    command = "uamqp " + " ".join(shlex.quote(a) for a in (args.argv or sys.argv[1:]))
    written = write_report(report, out, doc, command, plot_path=plot)
    for r in report["records"]:
        med = "-" if r["median_us"] is None else f"{r['median_us']:.3g}"
        loop = "-" if r["loop_median_us"] is None else f"{r['loop_median_us']:.3g}"
        total = "" if r["total_s"] is None else f"  total {r['total_s']:.3g} s"
        print(f"  {r['scenario']:<18} {r['method']:<12} step {med} us  loop {loop} us"
              f"{total}  {r['status']}  [{r['conditions']}]"
              + (f"  x{r['ratio_to_paper']:.0f} vs paper" if r["ratio_to_paper"] else ""))
    print("wrote " + ", ".join(str(p) for p in written.values()))
    return 0
