"""First-order (linearised) propagation of measured-FRF variances through the coupling.

With the uncoupled receptance ``Y`` (block diagonal), the signed Boolean
``B`` and the connector impedance ``Z``, the coupled receptance is
``Y_c = Y - Y B^T (I + Z B Y B^T)^-1 Z B Y``. Its differential is

    dY_c = L dY R,   L = I - Y_c B^T Z B,   R = I - B^T Z B Y_c,

so only coupled receptances at the requested DOFs and the connector DOFs
are needed. The measured channels enter linearly,
``dY[a, b] = kappa sum_pq M_out[a, p] dH[p, q] M_in[b, q]`` (virtual
points, frame, kind conversion ``kappa = (j w)^-p``), and for independent
complex-circular errors of variance ``v[p, q]``

    var Y_c[o, i] = |kappa|^2 sum_pq |(L M_out)[o, p]|^2 v[p, q] |(M_in^T R)[q, i]|^2,

one matrix product per line. A linear combination ``C Y_c`` (connector
forces) is handled by combining the rows of ``L M_out`` before squaring.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GridError
from ..frf import KIND_POWER, check_kind
from .model import HybridModel, connector_impedance, connector_rows, force_dofs, row_names

__all__ = ["LinearResult", "linear_variance", "linear_force_variance", "FirstOrder", "first_order",
           "first_order_forces"]


@dataclass(frozen=True, eq=False)
class LinearResult:
    """Nominal coupled values and their first-order variance.

    Attributes
    ----------
    freq : (n_f,) Hz
    value : (n_f, n_out, n_in) complex
        Nominal coupled values (SI units of ``kind``; N/N for forces).
    variance : (n_f, n_out, n_in) float
        ``E|dY|^2`` of each value (units of ``value`` squared).
    outputs, inputs : list of str
        Labels of the rows and columns.
    kind : str
    """

    freq: np.ndarray
    value: np.ndarray
    variance: np.ndarray
    outputs: list
    inputs: list
    kind: str

    @property
    def std(self) -> np.ndarray:
        """Standard deviation of the complex values, ``sqrt(E|dY|^2)``."""
        return np.sqrt(self.variance)

    @property
    def snr(self) -> np.ndarray:
        """``|value| / std`` (inf where the std is 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.variance > 0, np.abs(self.value) / self.std, np.inf)


def _check_variance(model: HybridModel, variance: np.ndarray) -> np.ndarray:
    v = np.asarray(variance, float)
    if v.shape != model.measured.shape:
        raise GridError(f"{model.measured.source or 'measured FRF'}: the variance has shape {v.shape}, "
                        f"expected the FRF's {model.measured.shape}")
    if not np.all(np.isfinite(v)) or (v < 0).any():
        raise GridError(f"{model.measured.source or 'measured FRF'}: the variance must be finite and >= 0")
    return v


def _sensitivities(model: HybridModel, outputs, inputs):
    """``L M_out`` (n_f, n_o, n_p) and ``M_in^T R`` (n_f, n_q, n_i) in receptance, plus the grid."""
    outs = [model.owner(d) for d in outputs]
    ins = [model.owner(d) for d in inputs]
    rows = connector_rows(model)
    labels, B = force_dofs(model)
    yc_oc = model.couple([d.full_label for d in outs], labels)
    yc_ci = model.couple(labels, [d.full_label for d in ins]).data
    freq = yc_oc.freq
    Z = connector_impedance(model.connectors, freq)
    W = (yc_oc.data @ B.T) @ Z                    # (n_f, n_o, m)
    V = Z @ (B @ yc_ci)                           # (n_f, m, n_i)
    mine = lambda d: d.group == model.name  # noqa: E731
    Mo_B = np.zeros((len(rows), len(model.measured.outputs)))
    Mi_B = np.zeros((len(rows), len(model.measured.inputs)))
    for r, (_, _, ta, tb) in enumerate(rows):
        for terms, s in ((ta, 1.0), (tb, -1.0)):
            for d, w in terms:
                if mine(d):
                    Mo_B[r] += s * w * model.measured_map([d], "outputs")[0]
                    Mi_B[r] += s * w * model.measured_map([d], "inputs")[0]
    Mo_o = np.zeros((len(outs), Mo_B.shape[1]))
    Mi_i = np.zeros((len(ins), Mi_B.shape[1]))
    for k, d in enumerate(outs):
        if mine(d):
            Mo_o[k] = model.measured_map([d], "outputs")[0]
    for k, d in enumerate(ins):
        if mine(d):
            Mi_i[k] = model.measured_map([d], "inputs")[0]
    left = Mo_o[None] - W @ Mo_B[None]
    right = Mi_i.T[None] - Mi_B.T[None] @ V
    return freq, left, right


def _propagate(model, freq, left, right, v) -> np.ndarray:
    if len(freq) != len(model.measured.freq) or not np.allclose(freq, model.measured.freq):
        raise GridError("linearised propagation: the coupling grid must be the measured FRF's grid")
    kappa2 = np.abs(model.kind_factor(freq)) ** 2
    return kappa2[:, None, None] * ((np.abs(left) ** 2) @ v @ (np.abs(right) ** 2))


def linear_variance(model: HybridModel, variance: np.ndarray, outputs, inputs,
                    kind: str = "receptance") -> LinearResult:
    """First-order variance of coupled FRFs at the requested DOFs only.

    Parameters
    ----------
    model : HybridModel
    variance : (n_f, n_out, n_in) float array
        ``E|dH|^2`` of each measured entry (see :func:`frf_variance`),
        entries independent and complex circular.
    outputs, inputs : sequences of global DOF labels
    kind : {"receptance", "mobility", "accelerance"}
        Kind of the result (SI).

    Returns
    -------
    LinearResult
    """
    check_kind(kind)
    v = _check_variance(model, variance)
    freq, left, right = _sensitivities(model, outputs, inputs)
    var = _propagate(model, freq, left, right, v)
    value = model.couple(list(outputs), list(inputs), kind=kind).data
    var = var * (2 * np.pi * freq[:, None, None]) ** (2 * KIND_POWER[kind])
    return LinearResult(freq, value, var, [str(o) for o in outputs], [str(i) for i in inputs], kind)


def linear_force_variance(model: HybridModel, variance: np.ndarray, inputs) -> LinearResult:
    """First-order variance of the connector forces per unit input force.

    The force of connector row r is ``Z (u_a - u_b)`` (see
    :func:`connector_forces`); its variance combines the sensitivities of
    the coupled receptances at the connector DOFs before squaring.

    Parameters
    ----------
    model : HybridModel
    variance : (n_f, n_out, n_in) float array
    inputs : sequence of global DOF labels

    Returns
    -------
    LinearResult
        ``outputs`` are ``"connector:direction"`` row names, values in N/N.
    """
    v = _check_variance(model, variance)
    labels, B = force_dofs(model)
    freq, left, right = _sensitivities(model, labels, inputs)
    C = connector_impedance(model.connectors, freq) @ B       # (n_f, m, n_dofs)
    var = _propagate(model, freq, C @ left, right, v)
    u = model.couple(labels, list(inputs)).data
    return LinearResult(freq, C @ u, var, row_names(model), [str(i) for i in inputs], "force")


# ------------------------------------------------------------ first-order samples
@dataclass(frozen=True, eq=False)
class FirstOrder:
    """The first-order (linearised) map from measured-FRF errors to coupled values.

    ``value + left @ dH @ right`` per line is the coupled value for a
    measured error ``dH`` to first order; :meth:`sample` draws ``dH`` as
    complex-circular Gaussian with the measured variances. Sampling this
    Gaussian costs two matrix products per line (no coupling solve), so
    non-linear statistics of the coupled values (peak estimates, path
    shares) get first-order bands cheaply.

    Attributes
    ----------
    freq : (n_f,) Hz
    value : (n_f, n_out, n_in) complex
        Nominal coupled values (SI units of ``kind``; N/N for ``kind="force"``).
    left : (n_f, n_out, n_channels) complex
        Sensitivity to the measured outputs, kind conversions included.
    right : (n_f, n_impacts, n_in) complex
    sigma : (n_f, n_channels, n_impacts) float
        ``sqrt(E|dH|^2 / 2)`` per part (real, imaginary).
    outputs, inputs : list of str
    """

    freq: np.ndarray
    value: np.ndarray
    left: np.ndarray
    right: np.ndarray
    sigma: np.ndarray
    outputs: list
    inputs: list
    kind: str

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One first-order sample of the coupled values, (n_f, n_out, n_in) complex.

        ``dH @ right`` has independent rows (one per measured output
        channel) with the (n_in, n_in) covariance ``sum_q v[p, q] right[q] right[q]^H``;
        it is drawn from that covariance's Cholesky factor (n_in normals per
        row instead of one per measured entry), then multiplied by ``left``.
        """
        chol = self._chol()
        z = rng.standard_normal(chol.shape[:-1] + (2,)).view(np.complex128)[..., 0] * np.sqrt(0.5)
        x = (chol @ z[..., None])[..., 0]                       # (n_f, n_channels, n_in)
        return self.value + self.left @ x

    def _chol(self) -> np.ndarray:
        cache = self.__dict__.get("_cache_chol")
        if cache is None:
            v = 2 * self.sigma ** 2                                 # (n_f, n_p, n_q)
            r = self.right                                          # (n_f, n_q, n_i)
            W = np.einsum("fpq,fqi,fqj->fpij", v, r, r.conj())      # (n_f, n_p, n_i, n_i)
            d = np.sqrt(np.einsum("...ii->...i", W).real)
            safe = np.where(d > 0, d, 1.0)
            Wn = W / (safe[..., :, None] * safe[..., None, :])
            n = W.shape[-1]
            Wn = Wn + (np.where(d > 0, 1e-12, 1.0)[..., :, None] * np.eye(n))  # round-off; rows of zero variance
            cache = d[..., :, None] * np.linalg.cholesky(Wn)
            object.__setattr__(self, "_cache_chol", cache)
        return cache

    def variance(self) -> np.ndarray:
        """``E|dY|^2`` of each value (equals :func:`linear_variance`'s)."""
        return (np.abs(self.left) ** 2) @ (2 * self.sigma ** 2) @ (np.abs(self.right) ** 2)

    def joint(self, other: FirstOrder) -> FirstOrder:
        """One map for the outputs of both (``self``'s first), for draws that serve both.

        ``other`` must have the same lines, measured variance and input side
        (``right``), as :func:`first_order` and :func:`first_order_forces`
        of one model and variance have; a sample of the joint map is then
        the samples of both with the same draws, side by side. ``kind`` is
        ``self``'s.
        """
        from ..errors import DofMismatchError

        same = (np.array_equal(self.freq, other.freq) and np.array_equal(self.right, other.right)
                and np.array_equal(self.sigma, other.sigma))
        if not same:
            raise DofMismatchError("joint first-order maps need the same lines, measured variance and inputs")
        return FirstOrder(self.freq, np.concatenate([self.value, other.value], axis=1),
                          np.concatenate([self.left, other.left], axis=1), self.right, self.sigma,
                          self.outputs + other.outputs, self.inputs, self.kind)

    def samples(self, n_samples: int, seed: int = 0, chunk: int = 16):
        """``n_samples`` samples, sample k drawn from ``SeedSequence(seed).spawn(n)[k]`` (generator).

        The same draws as :meth:`sample` with those generators, multiplied
        by ``left`` ``chunk`` samples at a time (one matrix product per line
        for all of them instead of one per sample).
        """
        chol = self._chol()
        n_f, n_p, n_i = chol.shape[:3]
        seeds = np.random.SeedSequence(seed).spawn(int(n_samples))
        for start in range(0, len(seeds), chunk):
            group = seeds[start:start + chunk]
            z = np.array([np.random.default_rng(s).standard_normal(chol.shape[:-1] + (2,)).view(np.complex128)[..., 0]
                          for s in group]) * np.sqrt(0.5)           # (c, n_f, n_p, n_i)
            x = (chol @ z[..., None])[..., 0]                       # (c, n_f, n_p, n_i)
            x = x.transpose(1, 2, 3, 0).reshape(n_f, n_p, -1)       # (n_f, n_p, n_i c)
            y = (self.left @ x).reshape(n_f, -1, n_i, len(group))
            for c in range(len(group)):
                yield self.value + y[..., c]


def first_order(model: HybridModel, variance: np.ndarray, outputs, inputs, kind: str = "receptance") -> FirstOrder:
    """The first-order map of coupled FRFs at the requested DOFs (see :class:`FirstOrder`).

    Parameters
    ----------
    model : HybridModel
    variance : (n_f, n_out, n_in) float array
        ``E|dH|^2`` of each measured entry.
    outputs, inputs : sequences of global DOF labels
    kind : str
        Kind of the coupled values (SI).

    Returns
    -------
    FirstOrder
    """
    check_kind(kind)
    v = _check_variance(model, variance)
    freq, left, right = _sensitivities(model, outputs, inputs)
    scale = model.kind_factor(freq) * (1j * 2 * np.pi * freq) ** KIND_POWER[kind]
    value = model.couple(list(outputs), list(inputs), kind=kind).data
    return FirstOrder(freq, value, left * scale[:, None, None], right, np.sqrt(v / 2.0),
                      [str(o) for o in outputs], [str(i) for i in inputs], kind)


def first_order_forces(model: HybridModel, variance: np.ndarray, inputs) -> FirstOrder:
    """The first-order map of the connector forces per unit input force (N/N).

    ``outputs`` are the ``"connector:direction"`` row names (as
    :func:`linear_force_variance`); ``kind`` is ``"force"``.
    """
    v = _check_variance(model, variance)
    labels, B = force_dofs(model)
    freq, left, right = _sensitivities(model, labels, inputs)
    C = connector_impedance(model.connectors, freq) @ B
    u = model.couple(labels, list(inputs)).data
    return FirstOrder(freq, C @ u, model.kind_factor(freq)[:, None, None] * (C @ left), right, np.sqrt(v / 2.0),
                      row_names(model), [str(i) for i in inputs], "force")
