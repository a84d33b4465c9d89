"""Shipped sweep studies (``pkm-dyn sweep NAME``), installed as ``pkm_dyn.validation_suite.studies``."""
