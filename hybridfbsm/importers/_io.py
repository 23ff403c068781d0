"""Helpers shared by the importers: atomic writes, text decoding, DOF collection, checks.

Nothing here knows a file format.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import ConfigError, DofMismatchError, FormatError


# ------------------------------------------------------------------ writing
def _file_mode(path: Path) -> int:
    """Permissions for a new file: those of the file it replaces, else 0o666 minus the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


#: resolved paths that an atomic write may create but not replace: outputs found new before a computation
#: (``cli_tools.check_new_files``); a file that appears there meanwhile is kept and the write refused
NEW_ONLY: set = set()


def publish(tmp: Path, path: Path) -> None:
    """Rename the finished ``tmp`` onto ``path``; for a path in :data:`NEW_ONLY` only if none is there now.

    Raises
    ------
    ConfigError
        A file appeared at a :data:`NEW_ONLY` path meanwhile (it is left as it is).
    """
    path = Path(path)
    if path.resolve() not in NEW_ONLY:
        os.replace(tmp, path)
        return
    appeared = ConfigError(f"{path}: a file appeared there while the output was computed; it is kept and nothing "
                           "was written (--force replaces it)")
    try:
        os.link(tmp, path)  # never replaces: fails if the name exists
    except FileExistsError:
        raise appeared from None
    except OSError:  # a file system without hard links
        if path.exists() or path.is_symlink():
            raise appeared from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


def check_writable(path: str | os.PathLike) -> Path:
    """The folder of an output ``path`` after checking that it exists, is writable and ``path`` is no folder.

    Raises
    ------
    ConfigError
        Names ``path`` and what is wrong.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ConfigError(f"cannot write {path}: it is a folder; give the output a file name")
    if not folder.is_dir():
        raise ConfigError(f"cannot write {path}: folder {folder} does not exist")
    try:  # a trial file: os.access trusts the permission bits, which /proc or a read-only mount contradict
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise ConfigError(f"cannot write {path}: folder {folder} is not writable ({exc.strerror or exc}); "
                          "choose another folder") from None
    os.close(fd)
    os.unlink(probe)
    return folder


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    The temporary file lives in the same folder, so :func:`os.replace` is an
    atomic rename. On any exception the temporary file is removed and
    ``path`` is left as it was (absent or with its old content).

    Parameters
    ----------
    path : path-like
        The final file name.

    Yields
    ------
    pathlib.Path
        Where the writer must write.
    """
    path = Path(path)
    folder = check_writable(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    os.close(fd)
    tmp = Path(tmp)
    os.chmod(tmp, _file_mode(path))
    try:
        yield tmp
        publish(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", **kwargs):
    """Open a temporary file beside ``path`` and rename it onto ``path`` on success.

    Parameters
    ----------
    path : path-like
        The final file name.
    mode : {"w", "wb"}
        Text or binary mode.
    **kwargs
        Passed to :func:`open` (``encoding``, ``newline``).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(path) as tmp:
        with open(tmp, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())


# ------------------------------------------------------------------ reading
def decode(raw: bytes) -> str:
    """Decode header text: UTF-8 if valid, else latin-1 (never fails).

    Lab systems write unit strings such as ``m/s²`` in latin-1; latin-1 maps
    every byte, so a header never fails to decode and byte positions stay
    column positions.
    """
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def check_file(path: str | os.PathLike) -> Path:
    """Return ``path`` as a Path after checking that it is a non-empty file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if not path.is_file():
        raise FormatError(f"{path}: is not a file")
    if path.stat().st_size == 0:
        raise FormatError(f"{path}: the file is empty")
    return path


def check_values(data: np.ndarray, where: str, allow_nan: bool = False, freq: np.ndarray | None = None,
                 outputs: DofTable | None = None, inputs: DofTable | None = None) -> None:
    """Refuse NaN (unless ``allow_nan``) and infinite values.

    Parameters
    ----------
    data : ndarray
        Values to check: one function (n_f,) or a matrix (n_f, n_out, n_in).
    where : str
        Text naming the file and record, used in the message.
    allow_nan : bool
        Accept NaN (missing values); infinities are always refused.
    freq : (n_f,) ndarray, optional
        Frequencies (Hz) of the lines, to name the line in the message.
    outputs, inputs : DofTable, optional
        DOFs of a matrix, to name the pair in the message.
    """
    bad = ~np.isfinite(data)
    if allow_nan:
        bad &= ~np.isnan(data)
    if bad.any():
        k = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), data.shape)
        what = data[k]
        fix = "" if allow_nan else " (NaN or infinite values are refused; give every value in the file)"
        if freq is not None and outputs is not None and inputs is not None and data.ndim == 3:
            raise FormatError(f"{where}: {pair_label(outputs[k[1]], inputs[k[2]])} at {freq[k[0]]:g} Hz: value "
                              f"{what} is not finite{fix}")
        if freq is not None and data.ndim == 1:
            raise FormatError(f"{where}: value {what} at {freq[k[0]]:g} Hz is not finite{fix}")
        raise FormatError(f"{where}: value {what} at index {tuple(int(i) for i in k)} is not finite{fix}")


#: A value this many times above its reference magnitude (the larger of its output/input pair's median magnitude and
#: the median of all pairs' medians) is refused as a corrupt cell. Real FRFs stay far below it: a lightly damped
#: resonance (damping ratio down to 1e-5) rises 1e4-1e5 above its pair's median, and a receptance's 1/omega^2 rise
#: towards a low first line adds at most about 1e6 over three decades of frequency, 1e11 together; a corrupt cell
#: (1e30, a float fill value such as 9.99e37, a mangled exponent) is 1e20 or more above.
OUTLIER_FACTOR = 1e12


def check_plausible(data: np.ndarray, freq: np.ndarray, outputs: DofTable, inputs: DofTable, where: str) -> None:
    """Refuse a value absurdly larger than the rest of its pair (a corrupt cell).

    Parameters
    ----------
    data : (n_f, n_out, n_in) complex ndarray
        The FRF values as read (any unit; NaN marks missing values).
    freq : (n_f,) ndarray
        Frequencies in Hz, for the message.
    outputs, inputs : DofTable
        The DOFs, for the message.
    where : str
        Text naming the file, used in the message.

    Raises
    ------
    FormatError
        Naming the pair, the frequency and the value, when one exceeds
        :data:`OUTLIER_FACTOR` times its reference magnitude.
    """
    n_f, n_out, n_in = data.shape
    if n_f < 3 or data.size == 0:
        return
    med = np.empty((n_out, n_in))
    peak = np.empty((n_out, n_in))
    line = np.empty((n_out, n_in), int)
    for i in range(n_out):  # one output at a time: no copy of the whole matrix
        a = np.abs(data[:, i, :])
        gap = np.isnan(a)
        if gap.any():
            with warnings.catch_warnings():  # a pair missing on every line has no median (NaN): never refused
                warnings.simplefilter("ignore", RuntimeWarning)
                med[i] = np.nanmedian(a, axis=0)
            a[gap] = 0.0
        else:
            med[i] = np.median(a, axis=0)
        line[i] = a.argmax(axis=0)
        peak[i] = a[line[i], np.arange(n_in)]
    typical = med[np.isfinite(med) & (med > 0)]
    if not typical.size:
        return
    ref = np.fmax(med, np.median(typical))
    ratio = peak / ref
    i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    if ratio[i, j] > OUTLIER_FACTOR:
        raise FormatError(
            f"{where}: {pair_label(outputs[i], inputs[j])} at {freq[line[i, j]]:g} Hz: |value| {peak[i, j]:.3g} is "
            f"{ratio[i, j]:.2g} times the pair's typical magnitude {ref[i, j]:.3g} (more than {OUTLIER_FACTOR:g} "
            "times is refused as a corrupt value); correct that value in the file")


class DofCollector:
    """Build a DOF table from DOFs met one by one, keeping the first sign seen.

    A DOF met again with the opposite sign maps to the same table position
    with sign -1, so data stored for ``1:-X`` lands in the ``1:+X`` row
    negated.
    """

    def __init__(self):
        self._dofs: list[Dof] = []
        self._index: dict[tuple, int] = {}

    def add(self, dof: Dof) -> tuple[int, int]:
        """Position and sign (+1/-1) of ``dof`` in the table, adding it if new."""
        i = self._index.get(dof.key)
        if i is None:
            i = len(self._dofs)
            self._index[dof.key] = i
            self._dofs.append(dof)
            return i, 1
        return i, dof.sign * self._dofs[i].sign

    def __len__(self):
        return len(self._dofs)

    def table(self) -> DofTable:
        """The DOFs met so far, in order of first appearance."""
        return DofTable(self._dofs)


def pair_label(out: Dof, inp: Dof) -> str:
    """``"1:+X/2:-Y"`` style label of an output/input pair."""
    return f"{out.full_label} / {inp.full_label}"


def missing_pairs_error(source: str, outputs: DofTable, inputs: DofTable, have: np.ndarray,
                        fix: str = "add their values to the file") -> DofMismatchError:
    """Error naming the output/input pairs that a matrix lacks and what to fix in the file.

    Parameters
    ----------
    source : str
        The file, for the message.
    outputs, inputs : DofTable
        The matrix's DOFs.
    have : (n_out, n_in) bool ndarray
        True where the file gives the pair.
    fix : str
        What to do about it in the file (format-specific).
    """
    miss = np.argwhere(~have)
    names = ", ".join(pair_label(outputs[i], inputs[j]) for i, j in miss[:6])
    more = f" and {len(miss) - 6} more" if len(miss) > 6 else ""
    return DofMismatchError(
        f"{source}: the FRF matrix {len(outputs)} outputs x {len(inputs)} inputs lacks {len(miss)} "
        f"output/input pair(s): {names}{more}; {fix}")


def band_slice(freq: np.ndarray, band, source: str = "") -> slice:
    """Index range of the lines with band[0] <= f <= band[1] (Hz); None means open."""
    from hybridfbsm.errors import GridError

    if band is None:
        return slice(0, len(freq))
    try:
        lo, hi = band
    except (TypeError, ValueError):
        raise GridError(f"band must be (f_min_hz, f_max_hz), got {band!r}") from None
    lo = -np.inf if lo is None else float(lo)
    hi = np.inf if hi is None else float(hi)
    if lo > hi:
        raise GridError(f"band ({lo:g}, {hi:g}) Hz is empty: f_min is above f_max")
    i0 = int(np.searchsorted(freq, lo, side="left"))
    i1 = int(np.searchsorted(freq, hi, side="right"))
    if i1 <= i0:
        at = f" of {source}" if source else ""
        raise GridError(f"no line{at} ({freq[0]:g}-{freq[-1]:g} Hz) lies in the band {lo:g}-{hi:g} Hz")
    return slice(i0, i1)


def check_scaled(data: np.ndarray, factor: float, where: str, freq=None) -> None:
    """Refuse values that overflow to infinity when multiplied by a unit ``factor`` (to SI).

    A stored 1e308 g/N is finite but 9.8e308 m/s^2/N is not: the file would be
    written as inf and refused by its own reader later.
    """
    if factor == 1.0 or not data.size:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        big = np.abs(data) * abs(factor)
    bad = ~np.isfinite(big) & np.isfinite(data)
    if bad.any():
        k = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), data.shape)
        at = f" at {freq[k[0]]:g} Hz" if freq is not None and data.ndim >= 1 and len(freq) == data.shape[0] else ""
        raise FormatError(f"{where}: value {data[k]:.6g}{at} overflows when converted to SI (x {factor:g}): "
                          "not a measured value")


def check_coherence(coh: np.ndarray | None, freq: np.ndarray, outputs: DofTable, inputs: DofTable,
                    where: str) -> np.ndarray | None:
    """Refuse a coherence outside [0, 1] (NaN = none for that pair); rounding within 1e-6 is clipped.

    Returns the (clipped) coherence, or None.
    """
    if coh is None:
        return None
    coh = np.asarray(coh, float)
    tol = 1e-6
    bad = (coh > 1 + tol) | (coh < -tol) | np.isinf(coh)
    if bad.any():
        k, i, j = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), coh.shape)
        raise FormatError(f"{where}: coherence {coh[k, i, j]:.6g} of {pair_label(outputs[i], inputs[j])} at "
                          f"{freq[k]:g} Hz is outside [0, 1] ({int(bad.sum())} value(s)); a coherence is a ratio "
                          "from 0 to 1")
    return np.clip(coh, 0.0, 1.0, where=~np.isnan(coh), out=coh.copy())
