"""Build of the compiled step kernel ``uamqp.step_kernel`` (src/kernel/step_kernel.cpp,
pybind11 + Eigen from the ``cmeel-eigen`` wheel; both are build requirements in
pyproject.toml) with DAQP 0.11.0's C sources (src/kernel/daqp, MIT). Everything else is in
pyproject.toml."""

import os
import sys
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension, build_ext
from setuptools import setup

DAQP = Path("src/kernel/daqp")
# the daqp wheel's own flags (its setup.py) without -DPROFILING (DAQP's timers)
DAQP_CFLAGS = ["-O3", "-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"]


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


class BuildExt(build_ext):
    """pybind11's build_ext; the C sources (DAQP) get C flags, not the C++ ones."""

    def build_extensions(self) -> None:
        compile_one = self.compiler._compile

        def _compile(obj, src, ext, cc_args, extra_postargs, pp_opts):
            if src.endswith(".c"):
                extra_postargs = [a for a in extra_postargs if not a.startswith("-std=c++")
                                  and a != "-O3"] + DAQP_CFLAGS
            compile_one(obj, src, ext, cc_args, extra_postargs, pp_opts)

        self.compiler._compile = _compile
        super().build_extensions()


setup(cmdclass={"build_ext": BuildExt}, ext_modules=[Pybind11Extension(
    "uamqp.step_kernel",
    ["src/kernel/step_kernel.cpp", *sorted(str(p) for p in (DAQP / "src").glob("*.c"))],
    include_dirs=[eigen_include(), str(DAQP / "include")],
    cxx_std=17, extra_compile_args=["-O3", "-g0"], define_macros=[("EIGEN_MPL2_ONLY", None)],
    # a machine without a C++17 compiler still installs: the numpy reference then runs
    # (uamqp.kernel logs it; tests/test_kernel.py fails there unless UAMQP_KERNEL=numpy)
    optional=True)])
