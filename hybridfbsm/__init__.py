"""hybridfbsm: hybrid FRF-based substructuring for propeller-shaft-hull systems.

The flow: files in (``importers``) -> FRFs (:mod:`hybridfbsm.frf`) ->
coupled FRFs (:mod:`hybridfbsm.coupling`) -> peaks (:mod:`hybridfbsm.peaks`)
-> correlation (:mod:`hybridfbsm.correlate`) -> report.
"""
from .dofs import Dof, DofTable, dof_list
from .errors import (ConfigError, DofMismatchError, FormatError, GridError, HybridFBSMError,
                     IllConditionedWarning, KindError)
from .frf import FRF, KINDS, join, unit_factor
from .modal import ModalModel, modes_from_matrices

__version__ = "0.1.0"  # the single source of the version (pyproject reads it)

__all__ = ["Dof", "DofTable", "dof_list", "FRF", "KINDS", "join", "unit_factor", "ModalModel",
           "modes_from_matrices", "HybridFBSMError", "FormatError", "DofMismatchError", "GridError",
           "KindError", "ConfigError", "IllConditionedWarning", "__version__"]
