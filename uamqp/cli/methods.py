"""``uamqp methods``: every method name and whether its backend is installed."""

from __future__ import annotations

import argparse

from uamqp.methods import available_methods, known_method_names


def cmd_methods(args: argparse.Namespace) -> int:
    avail = set(available_methods())
    for name in known_method_names():
        print(f"  {name:<16} {'available' if name in avail else 'not installed'}")
    return 0
