"""The book's build: offline assets, cached solves, papermill execution, Jupyter Book.

Its steps come from one registry (``registry.REGISTRY``: the search, then every study); notebooks
read a study's result with ``study(name, params)``. ``scheduler`` starts the steps, ``builder``
makes the whole book.
"""

from .assets import VENDOR, source_archive, vendor
from .builder import build, findings
from .student import student_notebook
from .scheduler import compute, planned_jobs, run_steps, study, whole_lines
from .notebooks import (EXTRA, GENERATED, NOTEBOOKS, STANDALONE, absolute_paths, chapter_parameters, check_parameters,
                        execute, inputs_key)
from .params import ROOT, VARIANT_CONFIGS, defaults, results_dir, setting_for, specs, sweep_mesh, variants
from .registry import REGISTRY, SEARCH_STEP, search_groups, step

__all__ = ["ROOT", "NOTEBOOKS", "STANDALONE", "EXTRA", "GENERATED", "VENDOR", "VARIANT_CONFIGS", "REGISTRY",
           "SEARCH_STEP", "defaults", "specs", "results_dir", "variants", "sweep_mesh", "setting_for", "vendor",
           "source_archive", "absolute_paths", "chapter_parameters", "check_parameters", "execute", "inputs_key",
           "compute", "run_steps", "planned_jobs", "study", "step", "search_groups", "build", "findings", "whole_lines",
           "student_notebook"]
