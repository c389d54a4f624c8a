"""``uamqp methods``: every method name and whether its backend is installed."""

from __future__ import annotations

import argparse

from uamqp.methods import available_methods, install_hint, known_method_names


def cmd_methods(args: argparse.Namespace) -> int:
    avail = set(available_methods())
    for name in known_method_names():
        state = "available" if name in avail else f"not installed: {install_hint(name)}"
        print(f"  {name:<16} {state}")
    return 0
