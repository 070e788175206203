"""Parameter studies on Dask: designs, case ids, the runner and the result store (generic: no bearings here).

See ambex.sweep.api for the Python API and `ambex sweep --help` for the command.
"""
from .api import Plan, SweepError, SweepSummary, plan, run_sweep
from .design import CaseFile, Design, DesignError, Spec, parse_spec, parse_vary, read_case_file
from .store import ResultStore, StudyConflict, read_results, read_series

__all__ = ["Design", "CaseFile", "Spec", "DesignError", "parse_spec", "parse_vary", "read_case_file", "plan",
           "run_sweep", "Plan", "SweepError", "SweepSummary", "ResultStore", "StudyConflict", "read_results",
           "read_series"]
