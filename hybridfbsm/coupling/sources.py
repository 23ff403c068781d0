"""Where a substructure's receptance comes from: stored FRFs, modes or matrices.

:class:`Substructure` wraps one source and answers receptance blocks in the
global frame for the DOFs an assembly asks for.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ..dofs import Dof, DofTable
from ..errors import ConfigError, DofMismatchError, GridError, KindError
from ..fe.model import direct_receptance
from ..frf import FRF, KIND_POWER, unit_factor
from ..interface import Frame, frame_map
from ..modal import ModalModel


def _match_lines(have: np.ndarray, want: np.ndarray, rtol: float = 1e-9) -> np.ndarray | None:
    """Positions of ``want`` in ``have`` when every line is there, else None."""
    pos = np.clip(np.searchsorted(have, want), 0, len(have) - 1)
    near = pos - 1
    near = np.where((near >= 0) & (np.abs(have[np.maximum(near, 0)] - want) < np.abs(have[pos] - want)), near, pos)
    ok = np.abs(have[near] - want) <= rtol * np.maximum(np.abs(want), 1.0)
    return near if ok.all() else None


def _as_slice(idx: np.ndarray):
    """A slice when ``idx`` is a contiguous increasing range, else idx."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def _gather(data: np.ndarray, lines, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """data[lines][:, rows][:, :, cols] in one pass (flat take when possible)."""
    lines = _as_slice(np.asarray(lines)) if not isinstance(lines, slice) else lines
    part = data[lines]
    n_r, n_c = data.shape[1], data.shape[2]
    if part.flags.c_contiguous:
        flat = part.reshape(part.shape[0], n_r * n_c)
        idx = (rows[:, None] * n_c + cols[None, :]).ravel()
        return np.take(flat, idx, axis=1).reshape(part.shape[0], len(rows), len(cols))
    return part[:, rows[:, None], cols[None, :]]


class _FrfSource:
    """Receptance from a stored FRF (any kind, converted per block)."""

    def __init__(self, frf: FRF, factor: float):
        self.frf = frf
        self.factor = factor
        self.power = KIND_POWER[frf.kind]
        self.freq = frf.freq
        self.outputs, self.inputs = frf.outputs, frf.inputs

    def _to_receptance(self, freq: np.ndarray) -> np.ndarray:
        if self.power and np.any(freq == 0):
            raise GridError(f"{self.frf.source or 'FRF'} ({self.frf.kind}): cannot convert to receptance at the "
                            "0 Hz line (division by omega); start the coupling grid above 0 Hz")
        w = 2 * np.pi * freq
        return self.factor / (1j * w) ** self.power if self.power else np.full(len(freq), self.factor, complex)

    def block(self, freq, lines, rows: list[Dof], cols: list[Dof]) -> np.ndarray:
        io, so = self.outputs.locate(rows)
        ii, si = self.inputs.locate(cols)
        scale = self._to_receptance(freq)
        if lines is None:  # resample (asked for): the needed rows/columns only
            part = FRF(self.frf.freq, _gather(self.frf.data, slice(None), io, ii),
                       [Dof(k, 0) for k in range(len(io))], [Dof(k, 0) for k in range(len(ii))])
            data = part.resample(freq).data
        else:
            data = _gather(self.frf.data, lines, io, ii)
        if self.power or self.factor != 1.0:
            data *= scale[:, None, None]
        if not (np.all(so == 1) and np.all(si == 1)):
            data *= np.outer(so, si)[None]
        return data


class _ModalSource:
    """Receptance synthesised from a modal model on any grid."""

    def __init__(self, model: ModalModel, residuals: bool):
        self.model, self.residuals = model, residuals
        self.freq = None
        self.outputs = self.inputs = model.dofs

    def block(self, freq, lines, rows, cols):
        ur, ir, sr = _unique(rows)
        uc, ic, sc = _unique(cols)
        y = self.model.frf(freq, ur, uc, residuals=self.residuals).data
        return y[:, ir[:, None], ic[None, :]] * np.outer(sr, sc)[None]


class _MatrixSource:
    """Receptance (K - w^2 M + j w C)^-1 of matrices, the needed columns only (:func:`direct_receptance`)."""

    def __init__(self, M, K, C, dofs: DofTable):
        self.M, self.K = np.asarray(M, float), np.asarray(K, float)
        self.C = np.zeros_like(self.K) if C is None else np.asarray(C, float)
        n = self.K.shape[0]
        if self.M.shape != (n, n) or self.C.shape != (n, n) or len(dofs) != n:
            raise DofMismatchError(f"matrices {self.M.shape}, {self.K.shape}, {self.C.shape} do not fit "
                                   f"{len(dofs)} DOF labels")
        self.freq = None
        self.outputs = self.inputs = dofs

    def block(self, freq, lines, rows, cols):
        ir, sr = self.outputs.locate(rows)
        ic, sc = self.inputs.locate(cols)
        return direct_receptance(freq, self.M, self.K, self.C, None, ir, ic, col_signs=sc) * sr[None, :, None]


def _unique(dofs: list[Dof]):
    """Distinct (node, axis) DOFs (sign +1) and, per input DOF, its position and sign."""
    keys, index, uniq = {}, [], []
    for d in dofs:
        k = (d.node, d.axis)
        if k not in keys:
            keys[k] = len(uniq)
            uniq.append(Dof(d.node, d.axis, 1, d.group))
        index.append(keys[k])
    return uniq, np.asarray(index, int), np.array([d.sign for d in dofs], float)


class Substructure:
    """A substructure as FRFs: measured, modal or from matrices.

    Parameters
    ----------
    name : str
        Name; it becomes the group of all its DOFs (labels such as
        ``"hull/101:+X"`` select them).
    frf : FRF
        Its FRFs in any kind (receptance, mobility, accelerance), converted
        to receptance internally. Interface DOFs must be both outputs and
        inputs; requested outputs must be among the outputs, requested
        inputs among the inputs.
    frame : Frame, optional
        Orientation of its axes in the global frame (default: global).
        Labels given to the assembly are in the global frame.
    units : str, optional
        Declared units of an FRF whose ``units`` are ``"unknown"`` (e.g.
        ``"g/N"``); refused for an FRF already in SI.

    See Also
    --------
    Substructure.from_modal, Substructure.from_matrices
    """

    def __init__(self, name: str, frf: FRF | None = None, *, frame: Frame | None = None, units: str | None = None,
                 _source=None):
        if not name or any(ch in name for ch in "/: \t"):
            raise ConfigError(f"substructure name {name!r} must be non-empty without '/', ':' or spaces")
        self.name = name
        self.frame = frame
        self.sign = 1.0
        self._nodes = None
        if _source is not None:
            self._source = _source
            return
        if not isinstance(frf, FRF):
            raise ConfigError(f"substructure {name!r}: frf must be an FRF, got {type(frf).__name__}")
        factor = 1.0
        if frf.units == "unknown":
            if units is None:
                raise KindError(f"substructure {name!r}: the FRF {frf.source or ''} has unknown units; declare them "
                                f"(units='g/N', '(m/s^2)/N', 'mm/N' ...) for its kind {frf.kind!r}")
            factor = unit_factor(units, frf.kind)
        elif units is not None and unit_factor(units, frf.kind) != 1.0:
            raise KindError(f"substructure {name!r}: the FRF is already in SI; do not declare units={units!r}")
        frf = replace(frf, outputs=frf.outputs.with_group(name), inputs=frf.inputs.with_group(name))
        self._source = _FrfSource(frf, factor)

    @classmethod
    def from_modal(cls, name: str, model: ModalModel, *, frame: Frame | None = None,
                   residuals: bool = True) -> Substructure:
        """Substructure whose receptance is synthesised from modes on demand.

        Parameters
        ----------
        name : str
            Substructure name (the group of its DOFs).
        model : ModalModel
        frame : Frame, optional
            Local axes in the global frame (default: the global axes).
        residuals : bool
            Add the model's upper and lower residuals (default True).
        """
        model = replace(model, dofs=model.dofs.with_group(name))
        return cls(name, frame=frame, _source=_ModalSource(model, residuals))

    @classmethod
    def from_matrices(cls, name: str, M, K, dofs, C=None, *, frame: Frame | None = None) -> Substructure:
        """Substructure from mass (kg), stiffness (N/m) and damping (N s/m) matrices.

        Parameters
        ----------
        name : str
            Substructure name (the group of its DOFs).
        M, K : (n, n) arrays or sparse matrices
            Mass (kg) and stiffness (N/m).
        dofs : DofTable or sequence of labels
            The DOF of each row.
        C : (n, n) array, optional
            Viscous damping (N s/m).
        frame : Frame, optional
            Local axes in the global frame (default: the global axes).
        """
        dofs = (dofs if isinstance(dofs, DofTable) else DofTable(dofs)).with_group(name)
        return cls(name, frame=frame, _source=_MatrixSource(M, K, C, dofs))

    def __repr__(self):
        kind = type(self._source).__name__.strip("_").replace("Source", "").lower()
        return f"Substructure({self.name!r}, {kind}, {len(self.outputs)} outputs x {len(self.inputs)} inputs)"

    @property
    def outputs(self) -> DofTable:
        """Local response DOFs."""
        return self._source.outputs

    @property
    def inputs(self) -> DofTable:
        """Local excitation DOFs."""
        return self._source.inputs

    @property
    def nodes(self) -> frozenset:
        """Node numbers that carry at least one output or input DOF."""
        if self._nodes is None:
            self._nodes = frozenset(d.node for d in self.outputs) | frozenset(d.node for d in self.inputs)
        return self._nodes

    @property
    def freq(self) -> np.ndarray | None:
        """Frequency grid (Hz) of an FRF substructure; None when any grid works."""
        return self._source.freq

    def negated(self) -> Substructure:
        """The same substructure entering with -Y (for decoupling)."""
        new = Substructure(self.name, frame=self.frame, _source=self._source)
        new.sign = -self.sign
        return new

    def local_dofs(self, dofs: Sequence[Dof]) -> list[Dof]:
        """Local DOFs the given global DOFs need (through the frame).

        Parameters
        ----------
        dofs : sequence of Dof
            Global DOFs of this substructure.
        """
        return frame_map(self.frame, dofs)[0]

    def check(self, dofs: Sequence[Dof], role: str, why: Sequence[str]):
        """Raise DofMismatchError when a DOF is missing from the outputs or inputs.

        Parameters
        ----------
        dofs : sequence of Dof
            Global DOFs needed.
        role : {"outputs", "inputs"}
            The side they are needed on.
        why : sequence of str
            Per DOF, why it is needed (the message names it, e.g. "connector 'stern' row").
        """
        table = self.outputs if role == "outputs" else self.inputs
        if all(table.contains(loc) for loc in self.local_dofs(dofs)):  # one frame map for all: the usual case
            return
        for d, reason in zip(dofs, why, strict=True):
            for loc in self.local_dofs([d]):
                if not table.contains(loc):
                    turned = "" if self.frame is None or self.frame.is_identity else \
                        f" (global {d.label} needs local {loc.label} through the frame)"
                    what = "response (output)" if role == "outputs" else "excitation (input)"
                    raise DofMismatchError(f"substructure {self.name!r}: {reason} {d.full_label} is not among its "
                                           f"{what} DOFs{turned}")

    def receptance(self, freq: np.ndarray, lines, rows: Sequence[Dof], cols: Sequence[Dof]) -> np.ndarray:
        """Receptance block in the global frame (m/N), times the sign (+1, or -1 when negated).

        Parameters
        ----------
        freq : (n_f,) Hz
        lines : index array into the substructure's grid, or None (any grid / resample)
        rows, cols : global DOFs (with signs)
        """
        lr, Tr = frame_map(self.frame, rows)
        lc, Tc = frame_map(self.frame, cols)
        sel_r, sel_c = _selection(Tr), _selection(Tc)
        if sel_r is not None and sel_c is not None:
            (pr, sr), (pc, sc) = sel_r, sel_c
            y = self._source.block(freq, lines, [lr[p] for p in pr], [lc[p] for p in pc])
            w = self.sign * np.outer(sr, sc)
            if not np.all(w == 1):
                y *= w[None]
            return y
        y = self._source.block(freq, lines, lr, lc)
        return self.sign * (Tr[None] @ y @ Tc.T[None])


def _selection(T: np.ndarray):
    """(positions, signs) when every row of T holds one +-1, else None."""
    nz = T != 0
    if not np.all(nz.sum(axis=1) == 1):
        return None
    pos = nz.argmax(axis=1)
    val = T[np.arange(len(T)), pos]
    if not np.all(np.abs(np.abs(val) - 1) < 1e-12):
        return None
    return pos, np.sign(val)
