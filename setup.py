"""Build of the compiled step kernel ``uamqp.step_kernel`` (src/kernel/step_kernel.cpp,
pybind11 + Eigen from the ``cmeel-eigen`` wheel; both are build requirements in
pyproject.toml). Everything else is in pyproject.toml."""

import os
import sys
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension
from setuptools import setup


def eigen_include() -> str:
    """Eigen's headers: $EIGEN3_INCLUDE_DIR, else the cmeel-eigen wheel on the build path."""
    env = os.environ.get("EIGEN3_INCLUDE_DIR")
    if env:
        return env
    for p in sys.path:
        d = Path(p) / "cmeel.prefix" / "include" / "eigen3"
        if (d / "Eigen" / "Core").is_file():
            return str(d)
    if Path("/usr/include/eigen3/Eigen/Core").is_file():
        return "/usr/include/eigen3"
    raise RuntimeError("Eigen headers not found: install cmeel-eigen or set EIGEN3_INCLUDE_DIR")


setup(ext_modules=[Pybind11Extension(
    "uamqp.step_kernel", ["src/kernel/step_kernel.cpp"], include_dirs=[eigen_include()],
    cxx_std=17, extra_compile_args=["-O3", "-g0"], define_macros=[("EIGEN_MPL2_ONLY", None)],
    # a machine without a C++17 compiler still installs: the numpy reference then runs
    # (uamqp.kernel logs it; tests/test_kernel.py fails there unless UAMQP_KERNEL=numpy)
    optional=True)])
