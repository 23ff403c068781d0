"""The FRF container and its conversions.

Frequency first: ``data`` has shape (n_f, n_out, n_in), complex128, SI units
of its ``kind``; ``freq`` is in Hz, one increasing 1-D array. File units are
converted by the importers with :func:`unit_factor`; an FRF whose file gave
no units carries ``units="unknown"`` so that nothing downstream assumes SI.
Operations return new objects.
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Literal, get_args

import numpy as np

from .dofs import DofLike, DofTable
from .errors import DofMismatchError, GridError, KindError

Kind = Literal["receptance", "mobility", "accelerance"]
KINDS: tuple[str, ...] = get_args(Kind)
#: power of (j omega) that turns a receptance into each kind
KIND_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}
SI_UNITS = {"receptance": "m/N", "mobility": "(m/s)/N", "accelerance": "(m/s^2)/N"}
G0 = 9.80665  # standard gravity, m/s^2


def check_kind(kind: str) -> str:
    """Return ``kind`` if it is one of :data:`KINDS`, else raise KindError."""
    if kind not in KINDS:
        raise KindError(f"unknown FRF kind {kind!r}: expected one of {', '.join(KINDS)}")
    return kind


_LEN = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "in": 0.0254, "ft": 0.3048}
_FORCE = {"n": 1.0, "kn": 1e3, "lbf": 4.4482216152605}


def unit_factor(unit: str, kind: str) -> float:
    """Factor that turns values in ``unit`` into SI values of ``kind``.

    Understands the spellings lab systems write: ``"g/N"``, ``"m/s^2/N"``,
    ``"(m/s2)/N"``, ``"(1/N)*(m/s²)"``, ``"mm/N"``, ``"m/s/N"``, ``"SI"``.

    Parameters
    ----------
    unit : str
        Unit string from a file or an argument.
    kind : str
        FRF kind the values are of.

    Returns
    -------
    float
        Multiply the file values by it.

    Raises
    ------
    KindError
        The unit is not understood, or does not fit the kind.
    """
    check_kind(kind)
    u = unit.strip().lower().replace(" ", "").replace("²", "^2").replace("**", "^")
    if u in ("si", ""):
        return 1.0
    m = re.fullmatch(r"\(1/([a-z]+)\)\*?\((.+)\)", u)  # the (1/N)*(m/s^2) form
    if m:
        u = f"{m[2]}/{m[1]}"
    u = u.replace("(", "").replace(")", "").replace("*", "")
    num, _, force = u.rpartition("/")
    if force not in _FORCE or not num:
        raise KindError(f"unit {unit!r} is not a response-per-force unit such as 'g/N' or '(m/s^2)/N'")
    f_force = _FORCE[force]
    if num == "g":
        power, f_len = 2, G0
    else:
        m = re.fullmatch(r"([a-z]+)(?:/s(\^?2)?)?", num)
        if not m or m[1] not in _LEN:
            raise KindError(f"unit {unit!r}: cannot read the response unit {num!r}")
        f_len = _LEN[m[1]]
        power = 0 if "/s" not in num else (2 if m[2] else 1)
    if power != KIND_POWER[kind]:
        raise KindError(f"unit {unit!r} is a {KINDS[power]} unit, but the FRF is declared {kind}")
    return f_len / f_force


def _as_table(dofs) -> DofTable:
    return dofs if isinstance(dofs, DofTable) else DofTable(dofs)


@dataclass(frozen=True, eq=False)
class FRF:
    """A matrix of frequency response functions.

    Parameters
    ----------
    freq : (n_f,) array
        Frequencies in Hz, strictly increasing.
    data : (n_f, n_out, n_in) complex array
        Responses in SI units of ``kind``.
    outputs, inputs : DofTable or iterable of labels
        Response and excitation DOFs.
    kind : {"receptance", "mobility", "accelerance"}
    units : {"SI", "unknown"}
        "unknown" when the source gave no units (values kept as read).
    coherence : (n_f, n_out, n_in) float array, optional
        Coherence beside the FRF when measured.
    source : str
        Where the data came from (file name), for messages.
    """

    freq: np.ndarray
    data: np.ndarray
    outputs: DofTable
    inputs: DofTable
    kind: str = "receptance"
    units: str = "SI"
    coherence: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        freq = np.asarray(self.freq, dtype=float)
        data = np.asarray(self.data, dtype=np.complex128)
        where = f" in {self.source}" if self.source else ""
        if data.ndim != 3:
            raise GridError(f"FRF data{where} must be (n_f, n_out, n_in), got shape {data.shape}")
        check_grid(freq, where=self.source)
        object.__setattr__(self, "freq", freq)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "outputs", _as_table(self.outputs))
        object.__setattr__(self, "inputs", _as_table(self.inputs))
        check_kind(self.kind)
        if self.units not in ("SI", "unknown"):
            raise KindError(f"FRF units{where} must be 'SI' or 'unknown', got {self.units!r}")
        shape = (len(freq), len(self.outputs), len(self.inputs))
        if data.shape != shape:
            raise GridError(f"FRF data{where} has shape {data.shape}, but freq/outputs/inputs give {shape}")
        if self.coherence is not None:
            coh = np.asarray(self.coherence, dtype=float)
            if coh.shape != shape:
                raise GridError(f"coherence{where} has shape {coh.shape}, expected {shape}")
            object.__setattr__(self, "coherence", coh)

    # ------------------------------------------------------------------ basics
    @property
    def omega(self) -> np.ndarray:
        """Angular frequency in rad/s."""
        return 2 * np.pi * self.freq

    @property
    def shape(self) -> tuple:
        return self.data.shape

    @property
    def unit_label(self) -> str:
        """Unit of the values, e.g. ``"(m/s^2)/N"`` (or ``"unknown"``)."""
        return SI_UNITS[self.kind] if self.units == "SI" else "unknown"

    def __repr__(self):
        return (f"FRF({self.kind}, {len(self.freq)} lines {self.freq[0]:g}-{self.freq[-1]:g} Hz, "
                f"{len(self.outputs)} outputs x {len(self.inputs)} inputs, units {self.unit_label})")

    def replace(self, **changes) -> FRF:
        """Copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            New values of fields, e.g. ``data=...`` or ``kind="mobility"``.
        """
        return replace(self, **changes)

    # --------------------------------------------------------------- selection
    def sel(self, outputs: Iterable[DofLike] | None = None, inputs: Iterable[DofLike] | None = None) -> FRF:
        """Select outputs and inputs by DOF (labels or Dof); returns an FRF.

        A requested DOF whose sign is opposite to the stored one gets its
        data negated. The selected DOFs keep the stored group and
        coordinates, whether asked for by label or by Dof.

        Parameters
        ----------
        outputs, inputs : iterables of Dof or labels, optional
            The rows and columns wanted, in that order (default: all).
        """
        data, coh = self.data, self.coherence
        outs, ins = self.outputs, self.inputs
        if outputs is not None:
            io, so, outs = self.outputs.pick(list(outputs) if not isinstance(outputs, str) else [outputs])
            data = data[:, io, :] * so[None, :, None]
            coh = None if coh is None else coh[:, io, :]
        if inputs is not None:
            ii, si, ins = self.inputs.pick(list(inputs) if not isinstance(inputs, str) else [inputs])
            data = data[:, :, ii] * si[None, None, :]
            coh = None if coh is None else coh[:, :, ii]
        return replace(self, data=data, outputs=outs, inputs=ins, coherence=coh)

    def band(self, f_min: float | None = None, f_max: float | None = None) -> FRF:
        """Lines with f_min <= f <= f_max (Hz).

        Parameters
        ----------
        f_min, f_max : float, optional
            Band edges (Hz); None leaves that side open.
        """
        lo = -np.inf if f_min is None else f_min
        hi = np.inf if f_max is None else f_max
        keep = (self.freq >= lo) & (self.freq <= hi)
        if not keep.any():
            raise GridError(f"no line of {self!r} lies in {lo:g}-{hi:g} Hz")
        if keep.all():  # as to_kind to its own kind: no copy of a large FRF
            return self
        coh = None if self.coherence is None else self.coherence[keep]
        return replace(self, freq=self.freq[keep], data=self.data[keep], coherence=coh)

    # -------------------------------------------------------------- conversion
    def to_kind(self, kind: str, at_zero: Literal["error", "drop"] = "error") -> FRF:
        """Convert between receptance, mobility and accelerance.

        Multiplies by (j omega)^p. Dividing by omega at a 0 Hz line is refused
        (``at_zero="error"``) unless the line is dropped (``at_zero="drop"``).

        Parameters
        ----------
        kind : {"receptance", "mobility", "accelerance"}
        at_zero : {"error", "drop"}
            What to do with a 0 Hz line when dividing by omega.
        """
        check_kind(kind)
        p = KIND_POWER[kind] - KIND_POWER[self.kind]
        if p == 0:
            return self
        frf = self
        if p < 0 and np.any(self.freq == 0):
            if at_zero != "drop":
                raise GridError(f"{self.source or 'FRF'}: cannot convert {self.kind} to {kind} at the 0 Hz line "
                                "(division by omega); drop it with band(f_min>0) or at_zero='drop'")
            frf = self.band(f_min=np.nextafter(0.0, 1.0))
        factor = (1j * frf.omega) ** p
        return replace(frf, data=frf.data * factor[:, None, None], kind=kind)

    def scaled(self, factor: float, units: str = "SI") -> FRF:
        """Values multiplied by ``factor`` (e.g. a unit factor), with new units.

        Parameters
        ----------
        factor : float
            Multiplier of the data.
        units : str
            The units of the result (e.g. "SI").
        """
        return replace(self, data=self.data * factor, units=units)

    # ------------------------------------------------------------------- grids
    def same_grid(self, other: FRF, rtol: float = 1e-9) -> bool:
        """True when both FRFs have the same frequency lines.

        Parameters
        ----------
        other : FRF
        rtol : float
            Relative tolerance on each line.
        """
        return len(self.freq) == len(other.freq) and np.allclose(self.freq, other.freq, rtol=rtol, atol=1e-12)

    def resample(self, freq: np.ndarray) -> FRF:
        """Linear interpolation (real and imaginary parts) onto ``freq`` (Hz).

        Explicit only: nothing resamples silently. The new grid must lie
        inside the old one.

        Parameters
        ----------
        freq : (n,) array
            The new lines (Hz).
        """
        freq = check_grid(np.asarray(freq, float), where="target grid")
        if freq[0] < self.freq[0] - 1e-9 or freq[-1] > self.freq[-1] + 1e-9:
            raise GridError(f"cannot resample {self!r} to {freq[0]:g}-{freq[-1]:g} Hz: outside its band")
        flat = self.data.reshape(len(self.freq), -1)
        new = np.empty((len(freq), flat.shape[1]), complex)
        for k in range(flat.shape[1]):
            new[:, k] = np.interp(freq, self.freq, flat[:, k].real) + 1j * np.interp(freq, self.freq, flat[:, k].imag)
        coh = None
        if self.coherence is not None:
            cf = self.coherence.reshape(len(self.freq), -1)
            coh = np.stack([np.interp(freq, self.freq, cf[:, k]) for k in range(cf.shape[1])], axis=1)
            coh = coh.reshape((len(freq),) + self.data.shape[1:])
        return replace(self, freq=freq, data=new.reshape((len(freq),) + self.data.shape[1:]), coherence=coh)

    # ------------------------------------------------------------------ checks
    def reciprocity(self) -> float:
        """Largest relative asymmetry max|H_ij - H_ji| / max|H| over a collocated square set.

        The outputs and inputs must be the same DOFs (in any order).
        """
        try:
            idx, sign = self.inputs.locate(self.outputs)
        except DofMismatchError as exc:
            raise DofMismatchError(f"reciprocity needs collocated outputs and inputs: {exc}") from None
        if len(self.inputs) != len(self.outputs):
            raise DofMismatchError("reciprocity needs as many inputs as outputs")
        h = self.data[:, :, idx] * sign[None, None, :]
        scale = np.abs(h).max()
        return float(np.abs(h - h.transpose(0, 2, 1)).max() / scale) if scale > 0 else 0.0


def check_grid(freq: np.ndarray, where: str = "") -> np.ndarray:
    """Check a frequency axis: 1-D, finite, non-negative, strictly increasing."""
    at = f" of {where}" if where else ""
    freq = np.asarray(freq, float)
    if freq.ndim != 1 or len(freq) == 0:
        raise GridError(f"frequency axis{at} must be a non-empty 1-D array, got shape {freq.shape}")
    if not np.all(np.isfinite(freq)):
        bad = int(np.flatnonzero(~np.isfinite(freq))[0])
        raise GridError(f"frequency axis{at} has a non-finite value at line {bad}")
    if freq[0] < 0:
        raise GridError(f"frequency axis{at} starts at {freq[0]:g} Hz: frequencies must be >= 0")
    steps = np.diff(freq)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise GridError(f"frequency axis{at} is not strictly increasing at line {k + 1} "
                        f"({freq[k]:g} Hz then {freq[k + 1]:g} Hz)")
    return freq


def _hz_list(freq: np.ndarray, most: int = 6) -> str:
    more = f" ... ({len(freq)} in all)" if len(freq) > most else ""
    return ", ".join(f"{f:g}" for f in freq[:most]) + more + " Hz"


def uneven_spacing(freq: np.ndarray) -> str | None:
    """Say how a frequency axis is unevenly spaced (naming lines that look missing), or None when it is even.

    A step differing by more than 1 % from the median step counts (values
    rounded in a text file stay well within that).

    Parameters
    ----------
    freq : (n_f,) array
        Strictly increasing frequencies in Hz.
    """
    freq = np.asarray(freq, float)
    if len(freq) < 3:
        return None
    steps = np.diff(freq)
    d = float(np.median(steps))
    off = np.flatnonzero(np.abs(steps - d) > 0.01 * d)
    if not off.size:
        return None
    k = int(off[0])
    text = (f"uneven line spacing: the step is {d:g} Hz, but {len(off)} step(s) differ, the first "
            f"{steps[k]:g} Hz from {freq[k]:g} to {freq[k + 1]:g} Hz")
    gaps = [freq[i] + d * np.arange(1, round(steps[i] / d)) for i in off
            if steps[i] > 1.5 * d and abs(steps[i] / d - round(steps[i] / d)) < 0.01 * round(steps[i] / d)]
    if gaps and len(gaps) == len(off):  # every odd step is whole missing lines
        text += f"; line(s) missing at {_hz_list(np.concatenate(gaps))}"
    return text


def grid_difference(freq: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lines of ``ref`` that ``freq`` lacks, and lines of ``freq`` that ``ref`` lacks (Hz).

    Lines closer than 1e-6 of the median step of ``ref`` are the same line.

    Parameters
    ----------
    freq, ref : (n,) arrays
        Strictly increasing frequencies in Hz.
    """
    freq, ref = np.asarray(freq, float), np.asarray(ref, float)
    tol = 1e-6 * (float(np.median(np.diff(ref))) if len(ref) > 1 else max(1.0, abs(ref[0])))

    def lacking(a, b):  # lines of b with no line of a near them
        k = np.clip(np.searchsorted(a, b), 1, max(len(a) - 1, 1))
        near = np.minimum(np.abs(a[k - 1] - b), np.abs(a[np.minimum(k, len(a) - 1)] - b))
        return b[near > tol]

    return lacking(freq, ref), lacking(ref, freq)


def join(frfs: list[FRF], along: Literal["outputs", "inputs"]) -> FRF:
    """Stack FRFs with the same grid and kind along outputs or inputs.

    Parameters
    ----------
    frfs : list of FRF
        Same grid, kind and units; the other side's DOFs equal.
    along : {"outputs", "inputs"}
        The side whose DOFs are concatenated.
    """
    first = frfs[0]
    for f in frfs[1:]:
        if not first.same_grid(f):
            raise GridError(f"cannot join {f!r} to {first!r}: frequency grids differ")
        if f.kind != first.kind or f.units != first.units:
            raise KindError(f"cannot join {f.kind} ({f.units}) to {first.kind} ({first.units}): convert first")
    axis = 1 if along == "outputs" else 2
    other = "inputs" if along == "outputs" else "outputs"
    for f in frfs[1:]:
        if getattr(f, other) != getattr(first, other):
            raise DofMismatchError(f"cannot join along {along}: the {other} differ")
    data = np.concatenate([f.data for f in frfs], axis=axis)
    dofs = DofTable([d for f in frfs for d in getattr(f, along)])
    cohs = [f.coherence for f in frfs]
    coh = None if any(c is None for c in cohs) else np.concatenate(cohs, axis=axis)
    return replace(first, data=data, coherence=coh, **{along: dofs})


def frf_example(kind: str = "receptance", n_dof: int = 2) -> FRF:
    """A small FRF with a closed form, for docs and tests: an SDOF or a 2-DOF chain.

    SDOF (``n_dof=1``): 1 kg on 1e4 N/m to ground with 2 N s/m (f_n = 15.92
    Hz, zeta = 0.01). 2-DOF: masses 1 and 0.5 kg, springs 1e4 (to ground)
    and 5e3 N/m (between), dampers 2 and 1 N s/m. DOFs ``1:+X`` (and
    ``2:+X``); 0.5 Hz steps from 0.5 to 60 Hz; ``Y = (K - w^2 M + j w C)^-1``
    converted to ``kind``.

    Examples
    --------
    >>> import numpy as np
    >>> sdof = frf_example(n_dof=1)
    >>> f_n = float(sdof.freq[np.argmax(np.abs(sdof.data[:, 0, 0]))])
    >>> round(f_n, 1), round(float(np.sqrt(1e4) / (2 * np.pi)), 2)
    (16.0, 15.92)
    >>> w = 2 * np.pi * sdof.freq
    >>> bool(np.allclose(sdof.data[:, 0, 0], 1 / (1e4 - w ** 2 + 2j * w), rtol=1e-13))
    True
    >>> frf_example("accelerance").shape
    (120, 2, 2)
    """
    if n_dof not in (1, 2):
        raise ValueError(f"frf_example has 1 or 2 DOFs, not {n_dof}")
    if n_dof == 1:
        M, K, C = np.eye(1), np.array([[1e4]]), np.array([[2.0]])
    else:
        M = np.diag([1.0, 0.5])
        K = np.array([[1.5e4, -5e3], [-5e3, 5e3]])
        C = np.array([[3.0, -1.0], [-1.0, 1.0]])
    freq = np.arange(0.5, 60.0 + 0.25, 0.5)
    w = 2 * np.pi * freq[:, None, None]
    data = np.linalg.inv(K[None] - w ** 2 * M[None] + 1j * w * C[None])
    labels = [f"{n}:+X" for n in range(1, n_dof + 1)]
    return FRF(freq, data, labels, labels, "receptance", source="frf_example").to_kind(kind)
