"""Provenance recorded next to every generated number: versions, machine, settings."""

from __future__ import annotations

import functools
import math
import os
import platform
import sys
from importlib import metadata
from typing import Any

import numpy as np

PACKAGES = ("uamqp", "numpy", "scipy", "pin", "qpsolvers", "osqp", "proxsuite", "daqp",
            "quadprog", "pydantic", "matplotlib")


def package_versions() -> dict[str, str]:
    """Installed versions of uamqp's dependencies ("not installed" where absent); read once
    per process (a sweep writes one summary per case)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    out = [("python", sys.version.split()[0])]
    for name in PACKAGES:
        try:
            out.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            out.append((name, "not installed"))
    return tuple(out)


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, str | int]:
    """CPU, core count, OS and Python build of this machine."""
    return {"cpu": cpu_model(), "cores": os.cpu_count() or 0,
            "platform": platform.platform(), "python": sys.version.split()[0],
            "machine": platform.machine()}


def json_safe(obj: Any) -> Any:
    """JSON-safe copy: NaN/inf become None, numpy scalars become Python numbers."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
