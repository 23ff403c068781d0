"""Forces through the connectors of a coupled assembly, and the power they carry.

One computation for the load paths, the export, the power flow and the
operating response: the coupled receptance at both sides of every connector
row (and at the inputs and any other outputs asked for) from one
:meth:`Assembly.couple` call, and each row's force from its impedance.
Rows are named ``"connector:direction"`` (``"stern_bearing:Y"``), the
load-path naming of the job.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dofs import Dof
from .results import CoupledResult, pick


@dataclass
class ConnectorForces:
    """Connector forces and motions per unit input force.

    Parameters
    ----------
    freq : (n_f,) Hz
    inputs : list of Dof
    rows : list of str
        ``"connector:direction"`` per connector row, in the assembly's order.
    bearing, direction : lists of str
        The connector and the direction ("X" ... "RZ") of each row.
    force : (n_f, m, n_in) complex
        ``Z (T_a u_a - T_b u_b)``: the force the connector puts on side b
        (the shaft, for a bearing), N/N (N m/N for a rotational row); the hull
        seat (side a) carries minus this.
    motion_a, motion_b : (n_f, m, n_in) complex
        Receptance of each row's point on side a / side b along the row (m/N).
    at_inputs : (n_f, n_in, n_in) complex
        Receptance between the inputs (m/N); its diagonal is the driving point.
    outputs : list of Dof
        Further outputs asked for.
    response : (n_f, n_out, n_in) complex
        Receptance of ``outputs`` to the inputs (m/N).
    rigid : (m,) bool
        Rigid rows (no impedance): their force is not known here (0).
    """

    freq: np.ndarray
    inputs: list
    rows: list
    bearing: list
    direction: list
    force: np.ndarray
    motion_a: np.ndarray
    motion_b: np.ndarray
    at_inputs: np.ndarray
    outputs: list
    response: np.ndarray
    rigid: np.ndarray

    def by_row(self) -> dict:
        """``"connector:direction"`` -> (n_f, n_in) force (the load paths' dict; rigid rows hold 0)."""
        return {r: self.force[:, k, :] for k, r in enumerate(self.rows)}

    def power_into_a(self) -> np.ndarray:
        """Active power into side a (the hull) per row, W per N^2 of input force amplitude, (n_f, m, n_in).

        ``P = 1/2 Re(F conj(v))`` with ``F = -force`` on the seat and
        ``v = j w u_a`` the seat velocity along the row; positive into side a.
        """
        w = 2 * np.pi * self.freq[:, None, None]
        return 0.5 * np.real(-self.force * np.conj(1j * w * self.motion_a))

    def power_injected(self) -> np.ndarray:
        """Active power a unit force puts in at each input, ``1/2 Re(conj(j w Y_ii))`` = -w Im(Y_ii)/2, (n_f, n_in)."""
        w = 2 * np.pi * self.freq[:, None]
        drive = np.diagonal(self.at_inputs, axis1=1, axis2=2)
        return 0.5 * np.real(np.conj(1j * w * drive))

    def select(self, lines) -> ConnectorForces:
        """The same quantities on a subset of the lines (index array into :attr:`freq`)."""
        i = np.asarray(lines, int)
        return ConnectorForces(self.freq[i], self.inputs, self.rows, self.bearing, self.direction, self.force[i],
                               self.motion_a[i], self.motion_b[i], self.at_inputs[i], self.outputs,
                               self.response[i], self.rigid)

    def loaded(self, amplitudes: np.ndarray, name: str = "load") -> ConnectorForces:
        """The same quantities for a load of complex amplitudes ``amplitudes`` (n_f, n_in) at the inputs.

        The result has one input column, ``name``; its injected power is
        ``1/2 Re(F^H v)`` over all the loaded inputs (cross terms included).
        """
        F = np.asarray(amplitudes, complex)[:, :, None]

        def mul(x):
            return x @ F

        u_in = mul(self.at_inputs)  # (n_f, n_in, 1) motion at each input under the whole load
        # a one-input "at_inputs" whose diagonal gives 1/2 Re(conj(j w F^H u)): F^H u = sum_j conj(F_j) u_j
        drive = np.sum(np.conj(F) * u_in, axis=1)[:, :, None]
        return ConnectorForces(self.freq, [name], self.rows, self.bearing, self.direction, mul(self.force),
                               mul(self.motion_a), mul(self.motion_b), drive, self.outputs, mul(self.response),
                               self.rigid)


def row_names(connectors) -> list[str]:
    """``"connector:direction"`` of every row of ``connectors``, in order.

    The one naming of connector rows in the load paths, the export, the
    power flow and the uncertainty results (:meth:`Connector.row_directions`,
    unsigned: ``"stern_bearing:Y"``).
    """
    return [f"{c.name}:{d}" for c in connectors for d in c.row_directions()]


def _select(coupled, outputs, inputs):
    """The receptance at ``outputs`` x ``inputs`` from ``coupled`` (a CoupledResult or FRF), or None."""
    if coupled is None:
        return None
    frfs = (coupled.frf, *coupled.sets) if isinstance(coupled, CoupledResult) else (coupled,)
    return pick([f for f in frfs if f.kind == "receptance"], outputs, inputs)


def connector_forces(assembly, inputs, outputs=(), freq=None, *, resample: bool = False,
                     memory_mb: float | None = 256.0, coupled=None) -> ConnectorForces:
    """Forces through every connector row per unit force at each input, from one coupling.

    Parameters
    ----------
    assembly : Assembly
    inputs : list of Dof or labels
        Global input DOFs (unit force each).
    outputs : list of Dof or labels, optional
        Further outputs whose receptance is wanted with the forces.
    freq : (n_f,) Hz, optional
        Lines to couple (default: the assembly's grid); with ``resample`` any lines inside it.
    resample, memory_mb : see :meth:`Assembly.couple`.
    coupled : CoupledResult or FRF, optional
        A coupled receptance of this assembly (m/N) on the lines wanted
        (the job's prediction coupling): selected from instead of coupling
        when it holds the connector DOFs, the inputs and ``outputs``.

    Returns
    -------
    ConnectorForces
    """
    ins = [Dof.parse(d) for d in inputs]
    extra = [Dof.parse(d) for d in outputs]
    cons = assembly.connectors
    side = list(dict.fromkeys(d for c in cons for s in "ab" for row in c.terms(s) for d, _ in row))
    outs = list(dict.fromkeys(side + ins + extra))
    res = _select(coupled, outs, ins)
    if res is None:
        res = assembly.couple(outs, ins, kind="receptance", freq=freq, resample=resample, diagnostics=False,
                              memory_mb=memory_mb)
    pos = {d: i for i, d in enumerate(outs)}
    f, data = res.freq, res.data
    n_f, n_in = len(f), len(ins)
    m = sum(c.size for c in cons)
    ua, ub = np.zeros((n_f, m, n_in), complex), np.zeros((n_f, m, n_in), complex)
    force = np.zeros((n_f, m, n_in), complex)
    rows, bearing, direction, rigid = [], [], [], []
    r0 = 0
    for c in cons:
        for r, (ta, tb) in enumerate(zip(c.terms("a"), c.terms("b"), strict=True)):
            for terms, target in ((ta, ua), (tb, ub)):
                for d, wt in terms:
                    target[:, r0 + r] += wt * data[:, pos[d]]
        sl = slice(r0, r0 + c.size)
        z = c.impedance(f, resample)
        z = z if z.ndim == 3 else z[:, :, None] * np.eye(c.size)  # per-direction values -> diagonal matrix
        force[:, sl] = z @ (ua[:, sl] - ub[:, sl])
        names = c.row_directions()
        direction += names
        bearing += [c.name] * c.size
        rows += [f"{c.name}:{n}" for n in names]
        rigid.append(c.rigid_rows())
        r0 += c.size
    at_inputs = data[:, [pos[d] for d in ins], :]
    response = data[:, [pos[d] for d in extra], :] if extra else np.zeros((n_f, 0, n_in), complex)
    return ConnectorForces(f, ins, rows, bearing, direction, force, ua, ub, at_inputs, extra, response,
                           np.concatenate(rigid) if rigid else np.zeros(0, bool))
