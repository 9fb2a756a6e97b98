"""Imports every format module so that each registers its readers and writers."""
import importlib

for _mod in ("ply", "obj", "off", "stl", "xyz", "nrrd", "metaimage", "nifti", "raw", "vtkxml"):
    try:
        importlib.import_module(f"{__package__}.{_mod}")
    except ModuleNotFoundError as exc:  # a format module not written yet
        if exc.name != f"{__package__}.{_mod}":
            raise
