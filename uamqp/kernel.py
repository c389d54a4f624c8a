"""Which implementation of the core step's glue runs: the compiled kernel or the numpy
reference.

The numpy code of :mod:`uamqp.robot.state`, :mod:`uamqp.core.rows`,
:mod:`uamqp.core.methods` (gj, egj), :mod:`uamqp.core.momentum_model` and the planner's
configuration integrator is the reference, and so is the QP step's glue in
:mod:`uamqp.qp.viability` (the viable box, the step's limit violation) and
:mod:`uamqp.qp.formulation` (the KKT shortcut, the problem arrays, the check of a backend's
answer, the status, and the polish / certificate on an active set). ``uamqp.step_kernel``
(C++/Eigen, src/kernel/step_kernel.cpp, built by ``pip install``) computes the same
equations from the same Pinocchio outputs in one call per item; tests/test_kernel.py pins
the two at 1e-10 on every shipped robot and over whole plans, tests/test_kernel_qp.py the QP
glue (the same boxes and decisions bit for bit, x to 1e-12), tests/test_kernel_polish.py the
polish (the same decisions, dq to its rounding bound).
The compiled kernel is used when it imports;
``UAMQP_KERNEL=numpy`` forces the reference, ``UAMQP_KERNEL=compiled`` makes a missing
build an error.
"""

from __future__ import annotations

import importlib
import logging
import os
from types import ModuleType

from uamqp.errors import ParameterError

CHOICES = ("auto", "compiled", "numpy")


def _load() -> ModuleType | None:
    choice = os.environ.get("UAMQP_KERNEL", "auto").strip().lower() or "auto"
    if choice not in CHOICES:
        raise ParameterError("UAMQP_KERNEL", choice, "'auto', 'compiled' or 'numpy'")
    if choice == "numpy":
        return None
    try:
        return importlib.import_module("uamqp.step_kernel")
    except ImportError as e:
        if choice == "compiled":
            raise
        logging.getLogger(__name__).info(
            "the compiled step kernel is not built (%s): the numpy reference runs; reinstall "
            "with a C++17 compiler on the machine (pip install -e .) for the fast step", e)
        return None


COMPILED: ModuleType | None = _load()
"""The compiled kernel module, or None when the numpy reference runs."""


def kernel_name() -> str:
    """``compiled`` or ``numpy``: which implementation runs in this process."""
    return "numpy" if COMPILED is None else "compiled"
