"""The compiled part of vpush: the 500 Hz torque PD and its sensing (``vpush_lib/sim/_fastpd.c``).

Everything else is in pyproject.toml. The extension is optional: where it does not build, the
simulator keeps its interpreted loop (same trajectories, slower)."""
from setuptools import Extension, setup

setup(ext_modules=[Extension("vpush_lib.sim._fastpd", ["vpush_lib/sim/_fastpd.c"],
                             extra_compile_args=["-O2", "-ffp-contract=off"], libraries=["dl"], optional=True)])
