"""The shipped mechanism descriptions (URDF + sidecar + README per folder), installed as
``pkm_dyn.descriptions`` and found by name with :func:`pkm_dyn.description.catalog.find_description`."""
