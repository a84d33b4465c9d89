"""Package layout only; the metadata lives in ``pyproject.toml``.

Every ``pkm_dyn`` package, plus two folders kept at the top of the repository and installed
inside the package: ``urdf/`` as :mod:`pkm_dyn.descriptions` (the shipped mechanism descriptions)
and ``validation/`` as :mod:`pkm_dyn.validation_suite` (the suite file and the benchmark). No
top-level ``validation`` module is installed.
"""
from setuptools import find_namespace_packages, find_packages, setup

# each folder under urdf/ holds data only; listing it as a (namespace) package is how setuptools
# wants data at any depth declared (pyproject.toml's package-data says which files)
DESCRIPTION_FOLDERS = [f"pkm_dyn.descriptions.{name}" for name in find_namespace_packages(where="urdf", exclude=["*__pycache__*"])]

setup(
    packages=find_packages(include=["pkm_dyn", "pkm_dyn.*"]) + ["pkm_dyn.descriptions", "pkm_dyn.validation_suite",
                                                                  "pkm_dyn.validation_suite.studies"]
    + DESCRIPTION_FOLDERS,
    package_dir={"pkm_dyn.descriptions": "urdf", "pkm_dyn.validation_suite": "validation"},
)
