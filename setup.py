"""Package layout only; the metadata lives in ``pyproject.toml``.

Every ``pkm_dyn`` package, plus two folders kept at the top of the repository and installed
inside the package: ``urdf/`` as :mod:`pkm_dyn.descriptions` (the shipped mechanism descriptions)
and ``validation/`` as :mod:`pkm_dyn.validation_suite` (the suite file and the benchmark). No
top-level ``validation`` module is installed.
"""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["pkm_dyn", "pkm_dyn.*"]) + ["pkm_dyn.descriptions", "pkm_dyn.validation_suite"],
    package_dir={"pkm_dyn.descriptions": "urdf", "pkm_dyn.validation_suite": "validation"},
)
