"""The result of a modal identification: modes, quality figures, residuals and the diagram."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from hybridfbsm.dofs import DofTable
from hybridfbsm.errors import ConfigError, DofMismatchError
from hybridfbsm.frf import FRF, check_grid, check_kind
from hybridfbsm.modal import ModalModel


@dataclass(frozen=True, eq=False)
class ModalEstimate:
    """Identified modes.

    Attributes
    ----------
    frequency_hz : (n_modes,) array
        Natural frequencies |lambda| / 2 pi in Hz.
    damping : (n_modes,) array
        Viscous damping ratios (-).
    poles : (n_modes,) complex array
        Poles lambda in rad/s.
    shapes : (n_out, n_modes) complex array
        Mode shapes at the outputs, largest component 1.
    participation : (n_in, n_modes) complex array
        Modal participation at the inputs, with residue A_r = shapes_r participation_r^T
        (receptance, m/N per rad/s).
    mpc : (n_modes,) array
        Modal phase collinearity (1 = real mode) of the shape, or of the
        participation vector when there are more inputs than outputs.
    mpd : (n_modes,) array
        Mean phase deviation in degrees (0 = real mode), of the same vector.
    residues : (n_modes, n_out, n_in) complex array
        LSFD residues of every FRF column.
    upper_residual, lower_residual : (n_out, n_in) arrays
        Residual flexibility (m/N) and residual inertia (1/kg, as -R/w^2).
    cluster_size : (n_modes,) int array
        Stable poles in each mode's cluster.
    diagram : StabilisationDiagram
    outputs, inputs : DofTable or None
    kind, units, source : str
        Of the FRF the modes were identified from.
    """

    frequency_hz: np.ndarray
    damping: np.ndarray
    poles: np.ndarray
    shapes: np.ndarray
    participation: np.ndarray
    mpc: np.ndarray
    mpd: np.ndarray
    residues: np.ndarray
    upper_residual: np.ndarray
    lower_residual: np.ndarray
    cluster_size: np.ndarray
    diagram: object = None
    outputs: DofTable | None = None
    inputs: DofTable | None = None
    kind: str = "receptance"
    units: str = "SI"
    source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n_modes(self) -> int:
        return len(self.frequency_hz)

    def __repr__(self):
        f = ", ".join(f"{x:.4g}" for x in self.frequency_hz[:8])
        more = " ..." if self.n_modes > 8 else ""
        return f"ModalEstimate({self.n_modes} modes: {f}{more} Hz{' from ' + self.source if self.source else ''})"

    def window_corrected(self, decay: float) -> ModalEstimate:
        """The modes with the damping of an exponential response window taken out.

        A response multiplied by ``exp(-decay t)`` has the FRF ``H(j w + decay)``: every pole
        moves by ``-decay`` (rad/s) and keeps its residue. The corrected poles are
        ``lambda + decay``; frequency and damping follow from them, and the residues (and so
        the synthesised FRF of the unwindowed structure) stay.

        Parameters
        ----------
        decay : float
            Decay rate of the window (1/s): ``ln(1 / w_end) / T`` for a window falling to
            ``w_end`` at the end of a record of ``T`` s (e.g. 25 % over 4 s: 0.3466).
        """
        decay = float(decay)
        if not np.isfinite(decay) or decay < 0:
            raise ConfigError(f"window decay = {decay!r}: expected a rate >= 0 (1/s)")
        poles = self.poles + decay
        return replace(self, poles=poles, frequency_hz=np.abs(poles) / (2 * np.pi), damping=-poles.real / np.abs(poles),
                       extra={**self.extra, "window_decay_per_s": decay})

    def with_dofs(self, outputs, inputs, kind: str, units: str = "SI", source: str = "") -> ModalEstimate:
        """The same estimate labelled with the FRF's DOFs, kind, units and source."""
        outs, ins = DofTable(outputs), DofTable(inputs)
        if len(outs) != self.shapes.shape[0] or len(ins) != self.participation.shape[0]:
            raise DofMismatchError(f"{len(outs)} outputs / {len(ins)} inputs for shapes of "
                                   f"{self.shapes.shape[0]} outputs and {self.participation.shape[0]} inputs")
        return replace(self, outputs=outs, inputs=ins, kind=check_kind(kind), units=units, source=source)

    # ---------------------------------------------------------------- tables
    def rows(self) -> list[dict]:
        """One dict per mode: mode, frequency_hz, damping, mpc, mpd_deg, cluster_size, participation."""
        names = self.inputs.labels if self.inputs is not None else [str(i) for i in range(len(self.participation))]
        out = []
        for k in range(self.n_modes):
            part = np.abs(self.participation[:, k])
            part = part / part.max() if part.max() > 0 else part
            out.append(dict(mode=k + 1, frequency_hz=float(self.frequency_hz[k]), damping=float(self.damping[k]),
                            mpc=float(self.mpc[k]), mpd=float(self.mpd[k]), mpd_deg=float(self.mpd[k]),
                            cluster_size=int(self.cluster_size[k]),
                            participation={n: float(v) for n, v in zip(names, part, strict=True)}))
        return out

    def to_frame(self):
        """The modes as a pandas DataFrame (one row per mode)."""
        import pandas as pd

        cols = ["mode", "frequency_hz", "damping", "mpc", "mpd_deg", "cluster_size"]
        return pd.DataFrame([{c: r[c] for c in cols} for r in self.rows()], columns=cols)

    # -------------------------------------------------------------- synthesis
    def frf(self, freq, kind: str | None = None) -> FRF:
        """Synthesise the fitted FRFs (complex modes + residuals) at the identified outputs and inputs.

        Parameters
        ----------
        freq : (n_f,) array
            Frequencies in Hz (> 0 when a lower residual is present).
        kind : str, optional
            Default: the kind of the identified FRF.
        """
        freq = check_grid(freq, where="synthesis grid")
        jw = 2j * np.pi * freq[:, None]
        a = 1 / (jw - self.poles[None, :])
        b = 1 / (jw - self.poles.conj()[None, :])
        data = np.einsum("fr,roi->foi", a, self.residues) + np.einsum("fr,roi->foi", b, self.residues.conj())
        data = data + self.upper_residual[None]
        if np.any(self.lower_residual):
            data = data - self.lower_residual[None] / (2 * np.pi * freq[:, None, None]) ** 2
        n_out, n_in = self.upper_residual.shape
        outs = self.outputs if self.outputs is not None else [f"{k + 1}:+X" for k in range(n_out)]
        ins = self.inputs if self.inputs is not None else [f"{k + 1}:+X" for k in range(n_in)]
        return FRF(freq, data, outs, ins, "receptance", self.units, source=self.source).to_kind(kind or self.kind)

    # ------------------------------------------------------------ modal model
    def driving_points(self) -> list[tuple[int, int, float]]:
        """(output index, input index, sign) of every collocated output/input pair."""
        if self.outputs is None or self.inputs is None:
            return []
        out = []
        for i, d in enumerate(self.inputs):
            if self.outputs.contains(d):
                o, s = self.outputs.locate([d])
                out.append((int(o[0]), i, float(s[0])))
        return out

    def to_modal_model(self, scaling: str = "auto") -> ModalModel:
        """Real normal modes as a :class:`~hybridfbsm.modal.ModalModel`.

        Parameters
        ----------
        scaling : {"auto", "mass", "unit"}
            "mass": mass-normalised through the strongest driving point of
            each mode, shapes at outputs and inputs, with the fitted
            residuals; "unit": output shapes with largest component 1 (the
            modal mass is not known, so FRF synthesis is not to scale);
            "auto": "mass" when a driving point exists.

        Raises
        ------
        DofMismatchError
            No DOF labels, or "mass" without a collocated output/input pair.
        """
        if self.outputs is None:
            raise DofMismatchError("the estimate has no DOF labels: identify it with identify_modes(frf) "
                                   "or label it with with_dofs()")
        if scaling not in ("auto", "mass", "unit"):
            raise ValueError(f"scaling {scaling!r}: expected auto, mass or unit")
        dps = self.driving_points()
        if scaling == "mass" and not dps:
            raise DofMismatchError(f"{self.source or 'estimate'}: no input DOF is also an output, so the shapes "
                                   "cannot be mass-normalised; use scaling='unit'")
        src = self.source or "modal identification"
        if scaling == "unit" or not dps:
            shapes = np.column_stack([_realise(self.shapes[:, k]) for k in range(self.n_modes)]) \
                if self.n_modes else np.zeros((len(self.outputs), 0))
            return ModalModel(self.frequency_hz, self.damping, shapes, self.outputs,
                              source=f"{src} (unit-scaled shapes, modal mass unknown)")
        return self._mass_model(dps, src)

    def _mass_model(self, dps, src) -> ModalModel:
        extra = [k for k, d in enumerate(self.inputs) if not self.outputs.contains(d)]
        dofs = DofTable(list(self.outputs) + [self.inputs[k] for k in extra])
        phi = np.zeros((len(dofs), self.n_modes))
        for r in range(self.n_modes):
            psi, lvec = self.shapes[:, r], self.participation[:, r]
            o, i, s = max(dps, key=lambda t: abs(psi[t[0]] * lvec[t[1]]))
            two_jwd = 2j * self.poles[r].imag
            c = np.sqrt(two_jwd * lvec[i] / (s * psi[o]))
            phi[:, r] = _realise(np.concatenate([c * psi, two_jwd * lvec[extra] / c]))
        n_out = len(self.outputs)
        idx_in = [self.outputs.locate([d])[0][0] if self.outputs.contains(d) else n_out + extra.index(k)
                  for k, d in enumerate(self.inputs)]
        ur, lr = (_square(res, n_out, idx_in, len(dofs)) for res in (self.upper_residual, self.lower_residual))
        return ModalModel(self.frequency_hz, self.damping, phi, dofs, upper_residual=ur, lower_residual=lr,
                          source=src)


def _realise(vec: np.ndarray) -> np.ndarray:
    """Nearest real vector: rotate onto the principal direction of (Re, Im), take the real part."""
    _, _, vt = np.linalg.svd(np.column_stack([vec.real, vec.imag]), full_matrices=False)
    theta = np.arctan2(vt[0, 1], vt[0, 0])
    real = (vec * np.exp(-1j * theta)).real
    return -real if real[np.argmax(np.abs(real))] < 0 else real


def _square(res: np.ndarray, n_out: int, idx_in: list[int], n_dof: int) -> np.ndarray:
    """Residual matrix over the model's DOFs: measured (o, i) entries, mirrored where (i, o) was not measured."""
    out = np.zeros((n_dof, n_dof))
    filled = np.zeros((n_dof, n_dof), bool)
    for o in range(n_out):
        for i, c in enumerate(idx_in):
            out[o, c] = res[o, i]
            filled[o, c] = True
    mirror = filled.T & ~filled
    out[mirror] = out.T[mirror]
    return out
