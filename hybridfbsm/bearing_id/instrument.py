"""The tests' instrument tolerances carried into the bearing estimates (a Type B uncertainty).

A misaligned or misplaced accelerometer, or a tilted or misplaced hammer
hit, is an error fixed for the whole test: it biases every line the same
way, so the scatter of the residuals (the sandwich covariance) never sees
it. Its effect on the estimates is found by a first-order parametric
bootstrap (see docs/bearing_id.md, "Intervals"):

1. the identified model (the estimate's connectors) is taken as the truth;
2. a draw gives every sensor a rotation (rotation vector normal, rms angle
   ``orientation_deg``) and an offset (normal, ``position_mm`` per
   component), and every hit a tilt about an axis normal to it (rms
   ``tilt_deg``) and an offset (``impact_position_mm``);
3. the hull test: the virtual points' sensors and impacts read the rigid
   seat motion through their true positions and directions, so the
   measured hull FRFs change by ``(R_u' - R_u) T_u H`` on the sensor rows
   and ``H T_f^T (R_f' - R_f)^T`` on the impact columns; the prediction is
   recoupled with them;
4. the assembly test: the shaft channels and hits read the model's motion
   (all six DOFs of their nodes, from a wider coupling computed once) in
   their true directions and positions; the test's hull channels, measured
   in one direction, are left as they are;
5. the estimate's error for that synthetic pair of tests is the
   Gauss-Newton step ``-(J^T J)^-1 J^T r`` of its residuals, with the
   Jacobian at the estimate;
6. the second moment of the errors over the draws (bias included) is the
   instrument covariance, added to the sandwich covariance.

Not included: sensor masses, and the misalignment of channels whose other
directions no test measures (the hull channels outside the virtual points).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..coupling import Connector, Substructure
from ..dofs import Dof
from ..uncertainty.linear import _sensitivities
from .fit import weighted_log_ratio

__all__ = ["Tolerances", "InstrumentBootstrap", "rotations"]


@dataclass(frozen=True)
class Tolerances:
    """RMS instrument errors of both tests.

    Attributes
    ----------
    orientation_deg : float
        RMS misalignment angle of a sensor (deg).
    position_mm : float
        Standard deviation of a sensor's position per component (mm).
    tilt_deg : float
        RMS tilt of a hammer hit from its nominal direction (deg).
    impact_position_mm : float
        Standard deviation of a hit's position per component (mm).
    """

    orientation_deg: float = 2.5
    position_mm: float = 2.0
    tilt_deg: float = 3.0
    impact_position_mm: float = 3.0

    @property
    def any(self) -> bool:
        """True when some tolerance is not zero."""
        return any(v > 0 for v in (self.orientation_deg, self.position_mm, self.tilt_deg, self.impact_position_mm))


def rotations(rv: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of rotation vectors (n, 3) (rad), by Rodrigues' formula."""
    rv = np.asarray(rv, float).reshape(-1, 3)
    theta = np.linalg.norm(rv, axis=1)
    axis = rv / np.where(theta > 0, theta, 1.0)[:, None]
    K = np.zeros((len(rv), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K = K - np.swapaxes(K, 1, 2)
    s, c = np.sin(theta)[:, None, None], (1 - np.cos(theta))[:, None, None]
    return np.eye(3)[None] + s * K + c * (K @ K)


def _sensors(rng, directions: np.ndarray, tol: Tolerances, per: np.ndarray | None = None):
    """True directions and offsets (m) of sensor channels; ``per[c]`` is channel c's sensor (shared draws)."""
    n = len(directions)
    per = np.arange(n) if per is None else per
    n_s = int(per.max()) + 1 if n else 0
    Q = rotations(rng.standard_normal((n_s, 3)) * np.deg2rad(tol.orientation_deg) / np.sqrt(3.0))
    offset = rng.standard_normal((n_s, 3)) * tol.position_mm * 1e-3
    return np.einsum("cij,cj->ci", Q[per], directions), offset[per]


def _hits(rng, directions: np.ndarray, tol: Tolerances):
    """True directions and offsets (m) of hits: each turned about an axis normal to it."""
    rv = rng.standard_normal((len(directions), 3)) * np.deg2rad(tol.tilt_deg) / np.sqrt(2.0)
    rv -= np.sum(rv * directions, axis=1, keepdims=True) * directions
    offset = rng.standard_normal((len(directions), 3)) * tol.impact_position_mm * 1e-3
    return np.einsum("cij,cj->ci", rotations(rv), directions), offset


def _left(A: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``A @ X[f]`` for every line (A (m, n), X (n_f, n, k)) as one matrix product."""
    n_f, n, k = X.shape
    return (A @ np.moveaxis(X, 0, 1).reshape(n, n_f * k)).reshape(-1, n_f, k).transpose(1, 0, 2)


def _right(X: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``X[f] @ B`` for every line (X (n_f, m, n), B (n, k)) as one matrix product."""
    n_f, m, n = X.shape
    return (X.reshape(n_f * m, n) @ B).reshape(n_f, m, -1)


def _idm(directions: np.ndarray, positions: np.ndarray, centre) -> np.ndarray:
    """Rigid interface modes ``[e, r x e]`` of channels (n, 6)."""
    return np.hstack([directions, np.cross(positions - np.asarray(centre, float), directions)])


class InstrumentBootstrap:
    """The instrument covariance of the estimates of one identification (see the module text).

    Parameters
    ----------
    hybrid : hybridfbsm.uncertainty.HybridModel
        The job's measured hull, virtual points, shaft and nominal connectors.
    shaft_model : FEModel
        The shaft model (for the six DOFs of every node the test uses).
    freq : (n_f,) Hz
    outputs, inputs : the test's global DOFs.
    tolerances : Tolerances
    n_draws : int
    seed : int
    """

    def __init__(self, hybrid, shaft_model, freq, outputs, inputs, tolerances: Tolerances, n_draws: int,
                 seed: int = 0):
        self.freq, self.tol, self.n_draws, self.seed = np.asarray(freq, float), tolerances, int(n_draws), seed
        self.outputs, self.inputs = list(outputs), list(inputs)
        self.ext_out = self._extended(self.outputs, shaft_model)
        self.ext_in = self._extended(self.inputs, shaft_model)
        shaft = next(s for s in hybrid.others if s.name == "shaft")
        labels = list(dict.fromkeys([d.label for d in shaft.outputs] + [d.label for d in shaft.inputs]
                                    + [d.label for d in self.ext_out + self.ext_in if d.group == "shaft"]))
        wide = Substructure("shaft", shaft_model.frf(self.freq, labels, labels, kind="receptance"), frame=shaft.frame)
        self.hybrid = hybrid
        self._terms = self._hull_terms()
        # the test's DOFs among the extended ones (a DOF given with sign -1 is the +1 one negated)
        self._out_pos, so = self._positions(self.outputs, self.ext_out)
        self._in_pos, si = self._positions(self.inputs, self.ext_in)
        self._signs = so[None, :, None] * si[None, None, :]
        self.wide = replace(hybrid, others=tuple(wide if s.name == "shaft" else s for s in hybrid.others))

    @staticmethod
    def _positions(dofs, ext) -> tuple[list, np.ndarray]:
        """Index into ``ext`` and sign of every DOF of ``dofs``."""
        pos = {d: k for k, d in enumerate(ext)}
        idx = [pos[d] if d in pos else pos[Dof(d.node, d.axis, 1, d.group)] for d in dofs]
        return idx, np.array([1.0 if d in pos else float(d.sign) for d in dofs])

    @staticmethod
    def _extended(dofs, shaft_model) -> list:
        """The DOFs (of the six) the shaft model has at every shaft node among ``dofs``; other DOFs as they are."""
        have = {(d.node, d.axis) for d in shaft_model.dofs}
        out = []
        for d in dofs:
            out += [Dof(d.node, a, 1, "shaft") for a in range(6) if (d.node, a) in have] if d.group == "shaft" \
                else [d]
        return list(dict.fromkeys(out))

    # ---------------------------------------------------------------- the assembly test
    def _test_mixing(self, rng, dofs, ext, hits: bool) -> np.ndarray:
        """``M`` (n, n_ext): the channels' readings of the extended DOFs for one draw."""
        pos = {d: k for k, d in enumerate(ext)}
        shaft = [c for c, d in enumerate(dofs) if d.group == "shaft" and d.axis < 3]
        e = np.array([dofs[c].sign * np.eye(3)[dofs[c].axis] for c in shaft]).reshape(-1, 3)
        if hits:
            n, dp = _hits(rng, e, self.tol)
        else:
            nodes = list(dict.fromkeys(dofs[c].node for c in shaft))
            n, dp = _sensors(rng, e, self.tol, np.array([nodes.index(dofs[c].node) for c in shaft], int))
        M = np.zeros((len(dofs), len(ext)))
        idx, sign = self._positions(dofs, ext)
        others = np.setdiff1d(np.arange(len(dofs)), shaft)  # hull channels and rotations: read as they are
        M[others, np.asarray(idx, int)[others]] = sign[others]
        for k, c in enumerate(shaft):
            coef = np.concatenate([n[k], np.cross(dp[k], n[k])])  # u(p + dp) = u + theta x dp
            for a in range(6):  # a node without rotations (a lumped point) reads its translations only
                col = pos.get(Dof(dofs[c].node, a, 1, "shaft"))
                if col is not None:
                    M[c, col] = coef[a]
        return M

    # ---------------------------------------------------------------- the hull test
    def _hull_terms(self) -> list:
        """Per virtual point and side: (side, point, sensor of each channel, channel rows or columns, signs)."""
        frf = self.hybrid.measured
        terms = []
        for vp in self.hybrid.points:
            if vp.n_dof != 6:
                continue
            if vp.sensors:
                io, so = frf.outputs.locate([c.dof for c in vp.sensors])
                nodes = list(dict.fromkeys(c.dof.node for c in vp.sensors))
                terms.append(("sensors", vp, np.array([nodes.index(c.dof.node) for c in vp.sensors], int), io, so))
            if vp.impacts:
                ii, si = frf.inputs.locate([c.dof for c in vp.impacts])
                terms.append(("impacts", vp, None, ii, si))
        return terms

    def _hull_draw(self, rng) -> list:
        """One draw: per term of :meth:`_hull_terms`, ``dR = R' - R`` of its channels (n_channels, 6)."""
        out = []
        for side, vp, per, _, _ in self._terms:
            chans = vp.sensors if side == "sensors" else vp.impacts
            e = np.array([c.direction for c in chans])
            p = np.array([c.position for c in chans])
            n, dp = _sensors(rng, e, self.tol, per) if side == "sensors" else _hits(rng, e, self.tol)
            out.append(_idm(n, p + dp, vp.centre) - _idm(e, p, vp.centre))
        return out

    def _hull_error(self, rng, shape) -> np.ndarray:
        """The change (n_f, n_out, n_in) of the hull FRFs after the virtual points, for one draw.

        On the measured FRFs a draw changes a point's sensor rows by
        ``S dR_u q`` (``q = T_u S H`` its seat motion, ``S`` the channel
        signs) and its impact columns by ``g dR_f^T S`` (``g = H S T_f^T`` the
        response to its seat loads); here they are taken through the virtual
        points (``T_out . T_in^T``).
        """
        H = self.hybrid.measured.data
        T_out, _, T_in, _ = self.hybrid._transforms()
        dH = np.zeros_like(H)
        for (side, vp, _, idx, sign), dR in zip(self._terms, self._hull_draw(rng), strict=True):
            if side == "sensors":
                q = _left(vp.T_u * sign[None, :], H[:, idx, :])
                dH[:, idx, :] += sign[None, :, None] * _left(dR, q)
            else:
                g = _right(H[:, :, idx] * sign[None, None, :], vp.T_f.T)
                dH[:, :, idx] += _right(g, dR.T) * sign[None, None, :]
        return _right(_left(T_out, dH), T_in.T)

    def _hull_maps(self, left: np.ndarray, right: np.ndarray) -> list:
        """Per term, the two factors that take its ``dR`` to the coupled receptance's change, to first order.

        ``left`` (n_f, n_o, n_ch) and ``right`` (n_f, n_imp, n_i) map a change of
        the measured FRFs to the coupled receptance
        (:func:`hybridfbsm.uncertainty.linear` sensitivities). A sensor term
        gives ``(left S) dR_u (q right)``, an impact term ``(left g) dR_f^T (S right)``.
        """
        H = self.hybrid.measured.data
        maps = []
        for side, vp, _, idx, sign in self._terms:
            if side == "sensors":
                q = _left(vp.T_u * sign[None, :], H[:, idx, :])
                maps.append((left[:, :, idx] * sign[None, None, :], q @ right))
            else:
                g = _right(H[:, :, idx] * sign[None, None, :], vp.T_f.T)
                maps.append((left @ g, right[:, idx, :] * sign[None, :, None]))
        return maps

    # ---------------------------------------------------------------- the covariance
    def connectors(self, misfit, params, p: np.ndarray) -> list:
        """The hybrid model's connectors with the identified rows at the impedances of ``p``."""
        d, _ = misfit.impedance(p)
        out = []
        for c in self.hybrid.connectors:
            rows = [(j, par.row) for j, par in enumerate(params) if par.bearing == c.name]
            if not rows:
                out.append(c)
                continue
            K, C = c.per_direction(self.freq)
            Z = K + 1j * 2 * np.pi * self.freq[:, None] * C
            for j, r in rows:
                Z[:, r] = d[:, j]
            out.append(Connector(c.name, c.dofs_a, c.dofs_b, stiffness=Z, damping=0.0, freq=self.freq,
                                 transform_a=c.transform_a, transform_b=c.transform_b))
        return out

    def covariance(self, misfit, params, p: np.ndarray, active: list) -> np.ndarray:
        """Second moment (n_active, n_active) of the estimate's error over the draws.

        Parameters
        ----------
        misfit : Misfit
            The fit's misfit (its points and weights are used as they are).
        params : list of Parameter
        p : (n_p,) the estimate
        active : list of int
            The parameters fitted.
        """
        if not active or self.n_draws < 1 or not self.tol.any:
            return np.zeros((len(active), len(active)))
        cons = tuple(self.connectors(misfit, params, p))
        Y_ext = replace(self.wide, connectors=cons).couple(self.ext_out, self.ext_in).data  # (n_f, n_eo, n_ei)
        model = replace(self.hybrid, connectors=cons)
        freq, left, right = _sensitivities(model, self.outputs, self.inputs)
        maps = self._hull_maps(left * model.kind_factor(freq)[:, None, None], right)
        _, J = misfit.evaluate(p)
        step = np.linalg.pinv(J[:, active].T @ J[:, active]) @ J[:, active].T
        f, o, i = misfit.points
        Y0 = Y_ext[:, self._out_pos][:, :, self._in_pos] * self._signs
        rng = np.random.default_rng(self.seed)
        errors = np.empty((self.n_draws, len(active)))
        for b in range(self.n_draws):
            Mo = self._test_mixing(rng, self.outputs, self.ext_out, hits=False)
            Mi = self._test_mixing(rng, self.inputs, self.ext_in, hits=True)
            T = _left(Mo, _right(Y_ext, Mi.T))[f, o, i]
            Y = Y0.copy()
            for (side, *_), (L, R), dR in zip(self._terms, maps, self._hull_draw(rng), strict=True):
                Y += _right(L, dR if side == "sensors" else dR.T) @ R
            with np.errstate(divide="ignore", invalid="ignore"):
                r = weighted_log_ratio(Y[f, o, i] / T, misfit.w)
            errors[b] = -step @ np.where(np.isfinite(r), r, 0.0)
        return errors.T @ errors / self.n_draws
