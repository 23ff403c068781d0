"""Exception and warning hierarchy.

Every error subclasses a builtin so callers can catch it either way; every
message names the file, dataset, DOF or frequency at fault and what was
expected.
"""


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


class DroppedDataNote(UserWarning):
    """Content of an input file that is not read (e.g. extra CSV columns); the CLI prints it as ``note: ...``."""


class IllConditionedWarning(UserWarning):
    """An interface problem whose matrix is nearly singular on some lines."""


class UnreliableDofWarning(UserWarning):
    """A connector row uses a virtual-point DOF whose noise-to-signal ratio exceeds the threshold over the band."""


class PoorlyPosedWarning(UserWarning):
    """A transfer-path inversion line with too few channels or a nearly singular FRF matrix."""


class KeptFilesWarning(UserWarning):
    """Files of an earlier report folder that a new report did not delete, and where they were kept."""
