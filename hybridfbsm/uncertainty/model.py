"""The hybrid model whose measured side is perturbed, and its linear maps.

:class:`HybridModel` holds what turns one measured FRF into coupled FRFs:
the virtual points, the measured substructure's frame, the other
substructures and the connectors. Monte Carlo calls
:meth:`HybridModel.couple` on perturbed copies of the measured FRF; the
linearised propagation uses :meth:`HybridModel.measured_map`, the constant
matrices that take the measured channels to global DOFs of the coupled
substructure (virtual-point reduction and frame rotation, both linear).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..coupling import Assembly, Connector, Substructure, forces
from ..dofs import Dof, DofTable
from ..errors import ConfigError, DofMismatchError
from ..frf import FRF, KIND_POWER
from ..interface import Frame, apply_virtual_points, frame_map, transform

__all__ = ["HybridModel", "connector_forces", "path_shares"]


@dataclass(frozen=True, eq=False)
class HybridModel:
    """A measured substructure (through virtual points) coupled to others.

    Parameters
    ----------
    measured : FRF
        The measured FRFs (SI, any kind), channels as in the file.
    name : str
        Name of the measured substructure in the assembly (e.g. ``"hull"``).
    points : sequence of VirtualPoint
        Virtual points applied to ``measured`` (``keep_others=True``); may be empty.
    others : sequence of Substructure
        The other (modelled) substructures.
    connectors : sequence of Connector
        Connectors, labels in the global frame.
    frame : Frame, optional
        Frame of the measured substructure.
    nominal : CoupledResult, optional
        The nominal coupling (receptance, m/N) of this model on the measured
        grid at some global DOFs (a job's prediction coupling, with its
        input sets): the nominal couplings select from it when it holds the
        DOFs asked for.
    """

    measured: FRF
    name: str
    points: tuple = ()
    others: tuple = ()
    connectors: tuple = ()
    frame: Frame | None = None
    nominal: object = None

    def __post_init__(self):
        if self.measured.units != "SI":
            raise ConfigError(f"{self.measured.source or 'measured FRF'}: units are {self.measured.units!r}; "
                              "scale the FRF to SI first (FRF.scaled(unit_factor(...)))")
        for key in ("points", "others", "connectors"):
            object.__setattr__(self, key, tuple(getattr(self, key)))

    @classmethod
    def from_setup(cls, inputs, setup, name: str = "hull") -> HybridModel:
        """From a job's ``read_inputs`` and ``setup`` results (read only): ``setup.hybrid`` when it has one.

        Parameters
        ----------
        inputs : hybridfbsm.pipeline.result.Inputs
        setup : hybridfbsm.pipeline.result.Setup
        name : str
            Name of the measured substructure in the job's assembly.
        """
        if getattr(setup, "hybrid", None) is not None and setup.hybrid.name == name:
            return setup.hybrid
        others = [s for n, s in setup.assembly.subs.items() if n != name]
        points = getattr(setup, "points", ()) or inputs.points  # the weighted points the prediction used
        return cls(inputs.hull_frf, name, points, others, setup.connectors, inputs.hull_frame)

    # ------------------------------------------------------------- coupling
    def reduced(self, measured: FRF | None = None) -> FRF:
        """The measured FRF after the virtual points.

        Applies ``T_out H T_in^T`` with the transforms that
        :func:`~hybridfbsm.interface.apply_virtual_points` uses (found once by
        probing it), without recomputing its consistency figures on every
        Monte Carlo sample.
        """
        frf = self.measured if measured is None else measured
        if not self.points:
            return frf
        T_out, outs, T_in, ins = self._transforms()
        return replace(frf, data=transform(frf.data, T_out, T_in), outputs=outs, inputs=ins, coherence=None)

    def assembly(self, measured: FRF | None = None) -> Assembly:
        """The assembly with ``measured`` (default: the nominal FRF) as the measured side."""
        sub = Substructure(self.name, self.reduced(measured), frame=self.frame)
        return Assembly([sub, *self.others], list(self.connectors))

    def couple(self, outputs, inputs, kind: str = "receptance", measured: FRF | None = None) -> FRF:
        """Coupled FRFs (SI, ``kind``) at global DOF labels on the measured grid, without diagnostics.

        The nominal (``measured`` None) is selected from :attr:`nominal` when that holds the DOFs.
        """
        nominal = self._nominal() if measured is None else None
        got = nominal.select(list(outputs), list(inputs)) if nominal is not None else None
        if got is not None:
            return got.to_kind(kind)
        return self.assembly(measured).couple(outputs, inputs, kind=kind, freq=self.measured.freq,
                                              diagnostics=False).frf

    def _nominal(self):
        """:attr:`nominal` when it is a receptance coupling on the measured grid (else None)."""
        nom = self.nominal
        if nom is None or nom.frf.kind != "receptance" or not np.array_equal(nom.freq, self.measured.freq):
            return None
        return nom

    def with_data(self, data: np.ndarray) -> FRF:
        """The measured FRF with its values replaced by ``data`` (same shape)."""
        return replace(self.measured, data=data)

    # ---------------------------------------------------------- linear maps
    def owner(self, dof) -> Dof:
        """A global DOF with its substructure's name as group (resolved from the node when missing)."""
        d = Dof.parse(dof)
        if d.group:
            return d
        outs, ins = self.measured_tables()
        hits = [self.name] if d.node in {x.node for x in outs} | {x.node for x in ins} else []
        hits += [s.name for s in self.others if d.node in s.nodes]
        if len(hits) != 1:
            raise DofMismatchError(f"DOF {d.label}: write it as 'name/{d.label}' (node found in {hits or 'none'})")
        return d.with_group(hits[0])

    def measured_tables(self) -> tuple[DofTable, DofTable]:
        """Output and input DOF tables of the reduced measured substructure (its local frame)."""
        t = self._transforms()
        return t[1], t[3]

    def _transforms(self):
        """(T_out, outputs, T_in, inputs): reduced = T_out @ measured @ T_in.T, found by probing."""
        cache = self.__dict__.get("_cache_t")
        if cache is None:
            cache = _probe_transforms(self.measured, self.points)
            object.__setattr__(self, "_cache_t", cache)
        return cache

    def measured_map(self, dofs: Sequence, side: str) -> np.ndarray:
        """Rows taking measured channels to global DOFs of the measured substructure.

        Parameters
        ----------
        dofs : sequence of Dof (global frame, group = ``name``, signed)
        side : {"outputs", "inputs"}

        Returns
        -------
        (len(dofs), n_channels) float array
            ``Y_global[a, b] = kappa * sum_pq M_out[a, p] H[p, q] M_in[b, q]``
            with ``kappa = (j w)^-p`` the kind conversion to receptance.
        """
        T_out, outs, T_in, ins = self._transforms()
        T, table = (T_out, outs) if side == "outputs" else (T_in, ins)
        table = table.with_group(self.name)
        rows = np.zeros((len(dofs), T.shape[1]))
        for k, d in enumerate(dofs):
            local, F = frame_map(self.frame, [d])
            idx, sign = table.locate(local)
            rows[k] = F[0] @ (sign[:, None] * T[idx])
        return rows

    def kind_factor(self, freq: np.ndarray) -> np.ndarray:
        """(n_f,) complex ``(j w)^-p``: measured kind -> receptance."""
        return (1j * 2 * np.pi * np.asarray(freq, float)) ** (-KIND_POWER[self.measured.kind])


def _probe_transforms(frf: FRF, points):
    """The virtual-point transforms as matrices, by applying them to unit FRFs."""
    n_o, n_i = len(frf.outputs), len(frf.inputs)
    if not points:
        return np.eye(n_o), frf.outputs, np.eye(n_i), frf.inputs
    sens = [replace(vp, impacts=()) for vp in points if vp.sensors]
    imps = [replace(vp, sensors=()) for vp in points if vp.impacts]
    lines = lambda n: np.arange(1.0, n + 1.0)  # noqa: E731 - any increasing grid
    probe_o = FRF(lines(n_o), np.eye(n_o)[:, :, None], frf.outputs, DofTable([frf.inputs[0]]))
    probe_i = FRF(lines(n_i), np.eye(n_i)[:, None, :], DofTable([frf.outputs[0]]), frf.inputs)
    ro = apply_virtual_points(probe_o, sens, keep_others=True).frf if sens else probe_o
    ri = apply_virtual_points(probe_i, imps, keep_others=True).frf if imps else probe_i
    return ro.data[:, :, 0].real.T.copy(), ro.outputs, ri.data[:, 0, :].real.T.copy(), ri.inputs


# ------------------------------------------------------------------ forces
def connector_rows(model: HybridModel):
    """Per connector row: (connector, row index, side-a terms, side-b terms), groups resolved.

    A side's terms are the (Dof, weight) pairs whose sum is the row's motion
    (:meth:`Connector.terms`): one DOF of weight 1, or several when the side
    reaches the row through a rigid offset (a spring point off its node).
    """
    rows = []
    for c in model.connectors:
        for r, (ta, tb) in enumerate(zip(c.terms("a"), c.terms("b"), strict=True)):
            rows.append((c, r, [(model.owner(d), w) for d, w in ta], [(model.owner(d), w) for d, w in tb]))
    return rows


def connector_impedance(connectors: Sequence[Connector], freq: np.ndarray) -> np.ndarray:
    """Block-diagonal connector impedance (n_f, m, m) over all rows (N/m, N m/rad).

    Raises
    ------
    ConfigError
        A rigid row (no finite impedance: the linearised forces and
        variances need elastic connectors; use Monte Carlo).
    """
    m = sum(c.size for c in connectors)
    Z = np.zeros((len(freq), m, m), complex)
    r = 0
    for c in connectors:
        if c.rigid_rows().any():
            raise ConfigError(f"connector {c.name!r} has rigid rows: the linearised propagation and the connector "
                              "forces need a finite impedance (use Monte Carlo, or a large finite stiffness)")
        z = c.impedance(freq)
        k = c.size
        Z[:, r:r + k, r:r + k] = z if z.ndim == 3 else z[:, :, None] * np.eye(k)
        r += k
    return Z


def force_dofs(model: HybridModel) -> tuple[list[str], np.ndarray]:
    """(labels, B): the connector DOFs and ``B`` (m, n_dofs), ``B u = T_a u_a - T_b u_b`` per row.

    ``B`` is the signed Boolean matrix for rows that join one DOF to one DOF;
    a row reached through a rigid offset carries the offset's weights.
    """
    rows = connector_rows(model)
    labels = list(dict.fromkeys(d.full_label for _, _, ta, tb in rows for d, _ in ta + tb))
    pos = {lab: k for k, lab in enumerate(labels)}
    B = np.zeros((len(rows), len(labels)))
    for r, (_, _, ta, tb) in enumerate(rows):
        for terms, sign in ((ta, 1.0), (tb, -1.0)):
            for d, w in terms:
                B[r, pos[d.full_label]] += sign * w
    return labels, B


def row_names(model: HybridModel) -> list[str]:
    """``"connector:direction"`` names of all connector rows (:func:`hybridfbsm.coupling.forces.row_names`)."""
    return forces.row_names(model.connectors)


def connector_forces(model: HybridModel, inputs, measured: FRF | None = None) -> tuple[list[str], np.ndarray]:
    """Force through each connector row per unit input force (N/N).

    The forces of :func:`hybridfbsm.coupling.forces.connector_forces` (the
    load paths' function and row names) on the model's assembly with
    ``measured``; the nominal is selected from :attr:`HybridModel.nominal`
    when that holds the connector DOFs.

    Parameters
    ----------
    model : HybridModel
    inputs : sequence of global DOF labels
    measured : FRF, optional
        A perturbed measured FRF (default: the nominal one).

    Returns
    -------
    names : list of str
        ``"connector:direction"`` per row.
    forces : (n_f, m, n_in) complex array
    """
    connector_impedance(model.connectors, model.measured.freq[:1])  # rigid rows: the error of the linear maps
    nominal = model._nominal() if measured is None else None  # connector_forces checks it holds the DOFs
    cf = forces.connector_forces(model.assembly(measured), [model.owner(d) for d in inputs],
                                 freq=model.measured.freq, coupled=nominal)
    return cf.rows, cf.force


def path_shares(forces: np.ndarray) -> np.ndarray:
    """Share of each connector row in the sum of RMS (over lines) forces, per input.

    Parameters
    ----------
    forces : (n_f, m, n_in) complex array

    Returns
    -------
    (m, n_in) float array, columns summing to 1
    """
    rms = np.sqrt(np.mean(np.abs(forces) ** 2, axis=0))
    return rms / rms.sum(axis=0, keepdims=True)
