"""``uamqp scenarios [--json]``: the shipped scenarios, by the name ``uamqp run`` takes, with
the first line of their descriptions."""

from __future__ import annotations

import argparse
import json

import yaml

from uamqp.scenarios.shipped import shipped_dir, shipped_files


def _first_line(path) -> str:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as e:  # a broken shipped file is named, not fatal here
        return f"(unreadable: {e})"
    text = " ".join(str(data.get("description", "")).split())
    return text if len(text) <= 100 else text[:97].rsplit(" ", 1)[0] + " ..."


def cmd_scenarios(args: argparse.Namespace) -> int:
    root = shipped_dir()
    rows = [(p.relative_to(root).with_suffix("").as_posix(), _first_line(p))
            for p in shipped_files()]
    if args.json:
        print(json.dumps([{"name": n, "description": d} for n, d in rows], indent=2))
        return 0
    width = max((len(n) for n, _ in rows), default=0)
    for name, desc in rows:
        print(f"  {name:<{width}}  {desc}")
    return 0
