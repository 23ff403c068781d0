"""Exception and warning hierarchy: every error and warning class of the package lives here.

Every error subclasses :class:`HybridFBSMError` and a builtin, so callers can
catch it either way (``except ValueError`` keeps working); every message names
the file, dataset, DOF or frequency at fault and what was expected. Every
warning subclasses :class:`HybridFBSMWarning` (a ``UserWarning``), so one
filter covers them all, e.g. ``warnings.simplefilter("error", HybridFBSMWarning)``.

::

    HybridFBSMError (Exception)
    +-- FormatError (ValueError)               a file or dataset that breaks its format
    +-- DofMismatchError (KeyError)            a DOF missing, ambiguous or duplicated
    +-- GridError (ValueError)                 frequency axes that do not match or cover
    +-- KindError (ValueError)                 an unknown or inconsistent FRF kind or unit
    +-- ConfigError (ValueError)               a job or configuration file that is inconsistent
    +-- CorrelationError (ValueError)          correlation inputs that do not fit together
    +-- PeakError (ValueError)                 a peak search that cannot be done as asked
    +-- SingularInterfaceError (LinAlgError)   a singular interface matrix
    +-- SchedulerError (ConnectionError)       a Dask scheduler that cannot be reached

    HybridFBSMWarning (UserWarning)
    +-- DroppedDataNote                        input content not read (the CLI prints ``note: ...``)
    +-- IllConditionedWarning                  a nearly singular interface matrix
    +-- UnreliableDofWarning                   a connector row on a noisy virtual-point DOF
    +-- PoorlyPosedWarning                     a poorly posed transfer-path inversion line
    +-- KeptFilesWarning                       files of an earlier report that were kept
    +-- ConvergenceWarning                     a bearing identification that did not converge

The old homes (``coupling.kernels``, ``correlate``, ``peaks.table``,
``uncertainty.montecarlo``, ``bearing_id.estimate``) import these same classes.
:class:`SingularInterfaceError` needs numpy's ``LinAlgError`` as a base, so it is
made on first access (PEP 562): importing this module, and the CLI parser, loads
no numpy.
"""

__all__ = ["HybridFBSMError", "FormatError", "DofMismatchError", "GridError", "KindError", "ConfigError",
           "CorrelationError", "PeakError", "SingularInterfaceError", "SchedulerError",  # noqa: F822 (PEP 562)
           "HybridFBSMWarning", "DroppedDataNote", "IllConditionedWarning", "UnreliableDofWarning",
           "PoorlyPosedWarning", "KeptFilesWarning", "ConvergenceWarning"]


# ---------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------
class HybridFBSMError(Exception):
    """Base class of all hybridfbsm errors."""


class FormatError(HybridFBSMError, ValueError):
    """A file or dataset does not follow its format, or holds bad values."""


class DofMismatchError(HybridFBSMError, KeyError):
    """A DOF that is needed is missing, ambiguous or duplicated."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class GridError(HybridFBSMError, ValueError):
    """Frequency axes that are not increasing, do not match or do not cover."""


class KindError(HybridFBSMError, ValueError):
    """An FRF kind or unit that is unknown or inconsistent."""


class ConfigError(HybridFBSMError, ValueError):
    """A configuration or job file that is incomplete or inconsistent."""


class CorrelationError(HybridFBSMError, ValueError):
    """Inputs to a correlation that do not fit together (shapes, zero vectors)."""


class PeakError(HybridFBSMError, ValueError):
    """A peak search that cannot be done as asked (bad signal or option)."""


class SchedulerError(HybridFBSMError, ConnectionError):
    """A Dask scheduler that cannot be reached (the message names the address)."""


def _singular_interface_error() -> type:
    import numpy as np

    class SingularInterfaceError(HybridFBSMError, np.linalg.LinAlgError):
        """The interface matrix is singular on some lines (the message names them)."""

    SingularInterfaceError.__module__ = __name__
    SingularInterfaceError.__qualname__ = "SingularInterfaceError"
    return SingularInterfaceError


def __getattr__(name):
    if name == "SingularInterfaceError":
        cls = globals()[name] = _singular_interface_error()
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | {"SingularInterfaceError"})


# ---------------------------------------------------------------------------
# warnings
# ---------------------------------------------------------------------------
class HybridFBSMWarning(UserWarning):
    """Base class of all hybridfbsm warnings (the CLI prints each as one line)."""


class DroppedDataNote(HybridFBSMWarning):
    """Content of an input file that is not read (e.g. extra CSV columns); the CLI prints it as ``note: ...``."""


class IllConditionedWarning(HybridFBSMWarning):
    """An interface problem whose matrix is nearly singular on some lines."""


class UnreliableDofWarning(HybridFBSMWarning):
    """A connector row uses a virtual-point DOF whose noise-to-signal ratio exceeds the threshold over the band."""


class PoorlyPosedWarning(HybridFBSMWarning):
    """A transfer-path inversion line with too few channels or a nearly singular FRF matrix."""


class KeptFilesWarning(HybridFBSMWarning):
    """Files of an earlier report folder that a new report did not delete, and where they were kept."""


class ConvergenceWarning(HybridFBSMWarning):
    """The bearing-identification misfit did not converge; the best point found is reported."""
