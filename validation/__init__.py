"""The validation suite, installed as ``pkm_dyn.validation_suite``: ``suite.yaml`` (every case
``pkm-dyn suite`` runs) and ``benchmark.py`` (``python -m pkm_dyn.validation_suite.benchmark``)."""
