"""``uamqp bench``: time the IK step and the whole loop of every method, placo's compiled
step as the reference line, and the validation simulator.

The options, the scenario names and the method names (each installed) are checked before the
pipeline is imported."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from uamqp.cli.cli_args import check_installed, check_int, parse_methods, report_page
from uamqp.kernel import kernel_name
from uamqp.method_names import known_method_names
from uamqp.reports.output import check_output_file, check_output_folder
from uamqp.scenarios.shipped import resolve_scenario, shipped_files


def default_scenarios() -> list[Path]:
    """The shipped scenarios/paper/*.yaml, scenarios/qp/*.yaml, then scenarios/spatial/*.yaml
    (those needing the optional robots wheel only when it is installed)."""
    from uamqp.robot.library import robots_available

    spatial = [p for p in shipped_files("spatial")
               if robots_available() or "example_robot" not in p.read_text(encoding="utf-8")]
    return shipped_files("paper") + shipped_files("qp") + spatial


def _check_specs(methods: list[str], scenarios: list) -> None:
    """Every ``name:key=value`` spec's options against its method, on every scenario."""
    from uamqp.methods import check_method_options, options_for
    from uamqp.reports.bench import parse_method_spec

    for spec in methods:
        name, overrides = parse_method_spec(spec)
        for sc in scenarios:
            own = options_for(name, sc.method.name, sc.method.options)
            check_method_options(name, {**own, **overrides}, sc.n_joints)


def cmd_bench(args: argparse.Namespace) -> int:
    check_int("--repeats", args.repeats, 1)
    check_int("--warmup", args.warmup, 0)
    methods = (parse_methods(args.methods, known_method_names()) if args.methods is not None
               else None)
    if methods is not None:
        check_installed("--methods", args.methods, methods)  # before any method runs
    paths = [resolve_scenario(p) for p in args.scenarios]
    out = check_output_folder(Path(args.out), "bench")
    # --doc '': no page; else --doc FILE, the checkout's page (--docs) or OUT/benchmarks.md
    doc = (None if args.doc == "" else check_output_file(
        report_page(args.doc, args.docs, "benchmarks.md") or out / "benchmarks.md"))
    if args.plot is None:  # beside the report (docs/figures/ for docs/benchmarks.md)
        inside = doc is None or doc.parent.resolve() == out.resolve()
        plot_path = (out if inside else doc.parent / "figures") / "bench_step_times.png"
    else:
        plot_path = Path(args.plot) if args.plot else out / "bench_step_times.png"
    plot = check_output_file(plot_path)
    from uamqp.scenarios.loader import load_scenario  # the schema first, then the robot

    scenarios = [load_scenario(p, methods=known_method_names())
                 for p in paths or default_scenarios()]
    _check_specs(methods or [], scenarios)
    from uamqp.reports.bench import check_conditions, run_bench, write_report  # the pipeline

    check_conditions(args.pin_cpu, args.gc_off, args.compare_conditions, args.placo_python)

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
        c = r.get("ctrl_median_us")
        ctrl = "" if c is None else f"  controller {c:.3g} us"
        total = "" if r["total_s"] is None else f"  total {r['total_s']:.3g} s"
        print(f"  {r['scenario']:<18} {r['method']:<12} step {med} us  loop {loop} us{ctrl}"
              f"{total}  {r['status']}  [{r['conditions']}]"
              + (f"  x{r['ratio_to_paper']:.0f} vs paper" if r["ratio_to_paper"] else ""))
    print(f"step kernel: {kernel_name()} (UAMQP_KERNEL=numpy forces the numpy reference)")
    print("wrote " + ", ".join(str(p) for p in written.values()))
    return 0
