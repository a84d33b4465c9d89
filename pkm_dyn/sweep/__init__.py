"""Design sweeps on Dask: ``pkm-dyn sweep STUDY.yaml`` (README, "Design sweeps").

- :mod:`.study`: the study file (schema ``study.schema.json``) and its cases;
- :mod:`.edit`: values in a description by URDF or sidecar path, on a copy;
- :mod:`.families`: the trajectory family (a circle or a move from every grid point);
- :mod:`.case`: one case to one table row (both solvers, peaks, RMS, residual);
- :mod:`.runner`: the cases on a Dask cluster (the only modules importing dask are it and
  :mod:`.benchmark`);
- :mod:`.table`, :mod:`.plots`: the results table and the figures; :mod:`.driver`: all of it.
"""
from .driver import SweepResult, find_study, run_study, shipped_studies
from .study import Case, Study, StudyError, load_study, study_cases

__all__ = ["run_study", "SweepResult", "find_study", "shipped_studies", "load_study", "study_cases", "Study", "Case",
           "StudyError"]
