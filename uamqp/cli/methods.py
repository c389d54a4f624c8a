"""``uamqp methods``: every method name and whether its backend is installed."""

from __future__ import annotations

import argparse

from uamqp.method_names import METHOD_NAMES


def cmd_methods(args: argparse.Namespace) -> int:
    for name, entry in METHOD_NAMES.items():
        state = "available" if entry.installed else f"not installed: {entry.hint}"
        print(f"  {name:<16} {state}")
    return 0
