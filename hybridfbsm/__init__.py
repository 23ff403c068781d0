"""hybridfbsm: hybrid FRF-based substructuring for propeller-shaft-hull systems.

The flow: files in (``importers``) -> FRFs (:mod:`hybridfbsm.frf`) ->
coupled FRFs (:mod:`hybridfbsm.coupling`) -> peaks (:mod:`hybridfbsm.peaks`)
-> correlation (:mod:`hybridfbsm.correlate`) -> report.

The names below are imported on first use (PEP 562), so that importing the
package, and ``hybridfbsm --help``, does not load numpy.
"""
from .errors import (
    ConfigError,
    ConvergenceWarning,
    CorrelationError,
    DofMismatchError,
    DroppedDataNote,
    FormatError,
    GridError,
    HybridFBSMError,
    HybridFBSMWarning,
    IllConditionedWarning,
    KeptFilesWarning,
    KindError,
    PeakError,
    PoorlyPosedWarning,
    SchedulerError,
    UnreliableDofWarning,
)

__version__ = "0.1.0"  # the single source of the version (pyproject reads it)

#: public name -> module it lives in (imported on first access)
_LAZY = {"Dof": "dofs", "DofTable": "dofs", "dof_list": "dofs", "FRF": "frf", "KINDS": "frf", "join": "frf",
         "unit_factor": "frf", "ModalModel": "modal", "modes_from_matrices": "modal",
         "SingularInterfaceError": "errors"}  # its LinAlgError base needs numpy

__all__ = ["Dof", "DofTable", "dof_list", "FRF", "KINDS", "join", "unit_factor", "ModalModel",
           "modes_from_matrices", "HybridFBSMError", "FormatError", "DofMismatchError", "GridError",
           "KindError", "ConfigError", "IllConditionedWarning", "__version__",
           # the rest of errors.__all__ (every error and warning class is exported here)
           "CorrelationError", "PeakError", "SingularInterfaceError", "SchedulerError", "HybridFBSMWarning",
           "DroppedDataNote", "UnreliableDofWarning", "PoorlyPosedWarning", "KeptFilesWarning",
           "ConvergenceWarning"]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
