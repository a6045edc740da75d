"""The compiled part of vpush: the 500 Hz torque PD and its sensing (``vpush_lib/sim/pdloop.c``).

Everything else is in pyproject.toml. The extension is optional: where it does not build, the
simulator keeps its interpreted loop (same trajectories, slower)."""
from setuptools import Extension, setup

setup(ext_modules=[Extension("vpush_lib.sim.pdloop", ["vpush_lib/sim/pdloop.c"],
                             extra_compile_args=["-O2", "-ffp-contract=off"], libraries=["dl"], optional=True)])
