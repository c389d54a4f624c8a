"""Progress of a long run on stderr: a bar on a terminal, one line per phase otherwise."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """One-line progress on stderr for long runs (quiet when stderr is not a terminal,
    except for a line per phase).

    Called as ``progress(phase, fraction)`` with ``fraction`` in [0, 1], the callback that
    :func:`uamqp.runner.run_scenario` takes.
    """

    def __init__(self, label: str, enabled: bool = True) -> None:
        self.label = label
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.phase = ""
        self.t0 = time.perf_counter()

    def __call__(self, phase: str, fraction: float) -> None:
        if not self.enabled:
            return
        if phase != self.phase:
            if self.phase and self.tty:
                sys.stderr.write("\n")
            self.phase = phase
            self.t0 = time.perf_counter()
            if not self.tty:
                sys.stderr.write(f"{self.label}: {phase} ...\n")
        if self.tty:
            bar = "#" * int(30 * fraction)
            el = time.perf_counter() - self.t0
            sys.stderr.write(f"\r{self.label}: {phase:<11} [{bar:<30}] {100 * fraction:5.1f}% "
                             f"{el:6.1f}s")
            if fraction >= 1.0:
                sys.stderr.write("\n")
                self.phase = ""
        sys.stderr.flush()
