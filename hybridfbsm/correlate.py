"""Correlation of test and model: shapes, FRFs and mode pairing.

Shape sets are (n_dof, n_modes) arrays, one mode per column (a 1-D array is
one mode); FRFs are frequency first. Everything is complex safe: shapes and
FRFs may be complex, and every criterion below is unchanged when a mode, or
an FRF, is multiplied by a complex constant (except CSF, which compares
amplitudes on purpose).

Definitions (``^H`` is the conjugate transpose)
-----------------------------------------------
* MAC ``(a, b) = |a^H b|^2 / ((a^H a)(b^H b))`` for every pair of columns.
* COMAC, per DOF i, over paired modes r (column r of both sets): each test
  column is scaled to unit norm and each model column by its modal scale
  factor ``MSF = (b^H a) / (b^H b)`` onto it, then
  ``COMAC_i = |sum_r a_ir conj(b_ir)|^2 / (sum_r |a_ir|^2 sum_r |b_ir|^2)``.
* FRAC, per FRF (channel), over frequency lines k:
  ``|sum_k a_k conj(b_k)|^2 / (sum_k |a_k|^2 sum_k |b_k|^2)``.
* CSAC, per frequency line, over the output DOFs of one input (the MAC of
  the two deflection shapes at that line):
  ``|a^H b|^2 / ((a^H a)(b^H b))``.
* CSF, per frequency line, the same vectors: ``2 |a^H b| / (a^H a + b^H b)``;
  1 only when the shapes and the amplitudes agree.

All of them lie in [0, 1].
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: pandas is imported where a table is made
    import pandas as pd

from .errors import CorrelationError, GridError, KindError
from .frf import FRF


# ---------------------------------------------------------------------------
# shapes
# ---------------------------------------------------------------------------
def _shapes(phi, name: str) -> np.ndarray:
    a = np.asarray(phi)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.size == 0:
        raise CorrelationError(f"{name} must be (n_dof, n_modes) or one mode (n_dof,), got shape {np.shape(phi)}")
    if not np.all(np.isfinite(a)):
        raise CorrelationError(f"{name} holds non-finite values")
    return a.astype(np.complex128)


def _norms(a: np.ndarray, name: str) -> np.ndarray:
    n = np.sum(np.abs(a) ** 2, axis=0)
    if np.any(n == 0):
        raise CorrelationError(f"{name} mode {int(np.flatnonzero(n == 0)[0])} is zero at every DOF")
    return n


def _same_dofs(a: np.ndarray, b: np.ndarray, na: str, nb: str):
    if a.shape[0] != b.shape[0]:
        raise CorrelationError(f"{na} has {a.shape[0]} DOFs but {nb} has {b.shape[0]}: "
                               "shapes must be given at the same DOFs in the same order")


def mac(phi_a, phi_b) -> np.ndarray:
    """Modal assurance criterion between every mode of two sets.

    Parameters
    ----------
    phi_a : (n_dof, n_a) or (n_dof,) array, real or complex
    phi_b : (n_dof, n_b) or (n_dof,) array, real or complex
        Shapes at the same DOFs, same order.

    Returns
    -------
    (n_a, n_b) float array
        Values in [0, 1]; 1 for shapes equal up to a complex factor.

    Raises
    ------
    CorrelationError
        Different DOF counts, or a mode that is zero everywhere.
    """
    a, b = _shapes(phi_a, "phi_a"), _shapes(phi_b, "phi_b")
    _same_dofs(a, b, "phi_a", "phi_b")
    cross = np.abs(a.conj().T @ b) ** 2
    return np.clip(cross / np.outer(_norms(a, "phi_a"), _norms(b, "phi_b")), 0.0, 1.0)


def automac(phi) -> np.ndarray:
    """MAC of a shape set with itself, (n_modes, n_modes), symmetric, unit diagonal."""
    return mac(phi, phi)


def comac(phi_a, phi_b) -> np.ndarray:
    """Coordinate modal assurance criterion per DOF of paired shape sets.

    Parameters
    ----------
    phi_a, phi_b : (n_dof, n_modes) arrays
        Paired shapes: column r of ``phi_a`` goes with column r of
        ``phi_b`` (select the pairs first, e.g. with :func:`pair_modes`).

    Returns
    -------
    (n_dof,) float array
        Values in [0, 1]; low values point at DOFs where the sets disagree.
        NaN at a DOF that is zero in every mode of either set.
    """
    a, b = _shapes(phi_a, "phi_a"), _shapes(phi_b, "phi_b")
    _same_dofs(a, b, "phi_a", "phi_b")
    if a.shape[1] != b.shape[1]:
        raise CorrelationError(f"comac needs paired sets: {a.shape[1]} modes in phi_a, {b.shape[1]} in phi_b")
    a = a / np.sqrt(_norms(a, "phi_a"))
    msf = np.sum(b.conj() * a, axis=0) / _norms(b, "phi_b")  # modal scale factor of b onto a
    b = b * msf
    num = np.abs(np.sum(a * b.conj(), axis=1)) ** 2
    den = np.sum(np.abs(a) ** 2, axis=1) * np.sum(np.abs(b) ** 2, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, np.clip(num / np.where(den > 0, den, 1.0), 0.0, 1.0), np.nan)


# ---------------------------------------------------------------------------
# FRFs
# ---------------------------------------------------------------------------
def _frf_pair(h_a, h_b) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(h_a, np.complex128), np.asarray(h_b, np.complex128)
    if a.shape != b.shape or a.ndim == 0:
        raise CorrelationError(f"FRFs to compare must have the same shape, got {a.shape} and {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise CorrelationError("FRFs to compare hold non-finite values")
    return a, b


def frac(h_a, h_b) -> np.ndarray | float:
    """Frequency response assurance criterion of each FRF, over frequency.

    Parameters
    ----------
    h_a, h_b : (n_f,) or (n_f, ...) complex arrays
        FRFs on the same lines, frequency first, e.g. (n_f, n_out, n_in).

    Returns
    -------
    float or array of shape ``h_a.shape[1:]``
        Values in [0, 1]; 1 for FRFs equal up to a complex factor. NaN for
        a channel that is zero on every line in either set.
    """
    a, b = _frf_pair(h_a, h_b)
    num = np.abs(np.sum(a * b.conj(), axis=0)) ** 2
    den = np.sum(np.abs(a) ** 2, axis=0) * np.sum(np.abs(b) ** 2, axis=0)
    out = _ratio(num, den)
    return float(out) if out.ndim == 0 else out


def _ratio(num, den) -> np.ndarray:
    num, den = np.asarray(num, float), np.asarray(den, float)
    safe = np.where(den > 0, den, 1.0)
    return np.where(den > 0, np.clip(num / safe, 0.0, 1.0), np.nan)


def _line_vectors(h, input_index, name) -> np.ndarray:
    if h.ndim == 2:
        return h
    if h.ndim == 3:
        if input_index is None:
            if h.shape[2] != 1:
                raise CorrelationError(f"{name} has {h.shape[2]} inputs: give input_index")
            input_index = 0
        if not -h.shape[2] <= input_index < h.shape[2]:
            raise CorrelationError(f"input_index {input_index} out of range for {h.shape[2]} inputs")
        return h[:, :, input_index]
    raise CorrelationError(f"{name} must be (n_f, n_dof) or (n_f, n_out, n_in), got shape {h.shape}")


def _line_products(h_a, h_b, input_index):
    a, b = _frf_pair(h_a, h_b)
    a, b = _line_vectors(a, input_index, "h_a"), _line_vectors(b, input_index, "h_b")
    cross = np.abs(np.sum(a.conj() * b, axis=1))
    return cross, np.sum(np.abs(a) ** 2, axis=1), np.sum(np.abs(b) ** 2, axis=1)


def csac(h_a, h_b, input_index: int | None = None) -> np.ndarray:
    """Cross signature assurance criterion at each line (shape agreement).

    Parameters
    ----------
    h_a, h_b : (n_f, n_dof) or (n_f, n_out, n_in) complex arrays
        FRFs on the same lines; the vector at a line is the column of one
        input across the outputs.
    input_index : int, optional
        The input; needed when there are several.

    Returns
    -------
    (n_f,) float array
        ``|a^H b|^2 / ((a^H a)(b^H b))`` per line, in [0, 1]; NaN where a
        vector is zero.
    """
    cross, na, nb = _line_products(h_a, h_b, input_index)
    return _ratio(cross ** 2, na * nb)


def csf(h_a, h_b, input_index: int | None = None) -> np.ndarray:
    """Cross signature scale factor at each line (shape and amplitude agreement).

    Same arguments as :func:`csac`. Returns ``2 |a^H b| / (a^H a + b^H b)``
    per line, (n_f,), in [0, 1]; 1 only for equal vectors up to a phase;
    NaN where both vectors are zero.
    """
    cross, na, nb = _line_products(h_a, h_b, input_index)
    return _ratio(2 * cross, na + nb)


# ---------------------------------------------------------------------------
# pairing
# ---------------------------------------------------------------------------
def _freqs(f, name) -> np.ndarray:
    f = np.atleast_1d(np.asarray(f, float))
    if f.ndim != 1:
        raise CorrelationError(f"{name} must be 1-D, got shape {f.shape}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise CorrelationError(f"{name} must hold finite frequencies > 0 Hz")
    return f


def _in_window(f_test, f_model, freq_window) -> np.ndarray:
    if not freq_window > 0:
        raise CorrelationError(f"freq_window must be > 0 (a fraction of the test frequency), got {freq_window!r}")
    return np.abs(f_model[None, :] - f_test[:, None]) <= freq_window * f_test[:, None]


def _greedy(score: np.ndarray, allowed: np.ndarray, tie: np.ndarray) -> np.ndarray:
    """One-to-one pairs taking the best ``score`` first (ties: smaller ``tie``)."""
    cand = np.argwhere(allowed)
    order = np.lexsort((tie[allowed], -score[allowed]))
    used_t, used_m, pairs = set(), set(), []
    for i, j in cand[order]:
        if i not in used_t and j not in used_m:
            used_t.add(i)
            used_m.add(j)
            pairs.append((i, j))
    return _as_pairs(pairs)


def _as_pairs(pairs) -> np.ndarray:
    out = np.array(sorted(pairs), dtype=int).reshape(-1, 2)
    return out


def pair_modes(f_test, phi_test, f_model, phi_model, *, mac_min: float = 0.6, freq_window: float = 0.2,
               method: str = "greedy") -> np.ndarray:
    """Pair test and model modes one-to-one by MAC within a frequency window.

    A pair is admissible when ``MAC >= mac_min`` and
    ``|f_model - f_test| <= freq_window * f_test``.

    Parameters
    ----------
    f_test : (n_t,) array
        Test natural frequencies, Hz.
    phi_test : (n_dof, n_t) array
        Test shapes.
    f_model : (n_m,) array
        Model natural frequencies, Hz.
    phi_model : (n_dof, n_m) array
        Model shapes at the same DOFs.
    mac_min : float
        Least MAC of a pair.
    freq_window : float
        Largest relative frequency difference (0.2 = 20 %).
    method : {"greedy", "hungarian"}
        "greedy": repeatedly take the admissible pair of highest MAC (ties:
        smaller frequency error). "hungarian": the admissible pairs of
        greatest total MAC (``scipy.optimize.linear_sum_assignment``).
        Both give the same pairs whatever the order of either set.

    Returns
    -------
    (n_pairs, 2) int array
        Rows ``(test_index, model_index)``, sorted by test index.
    """
    from scipy.optimize import linear_sum_assignment

    ft, fm = _freqs(f_test, "f_test"), _freqs(f_model, "f_model")
    m = mac(phi_test, phi_model)
    if m.shape != (len(ft), len(fm)):
        raise CorrelationError(f"{len(ft)} test and {len(fm)} model frequencies but shapes give "
                               f"{m.shape[0]} and {m.shape[1]} modes")
    if not 0 <= mac_min <= 1:
        raise CorrelationError(f"mac_min must lie in [0, 1], got {mac_min!r}")
    allowed = _in_window(ft, fm, freq_window) & (m >= mac_min)
    rel = np.abs(fm[None, :] - ft[:, None]) / ft[:, None]
    if method == "greedy":
        return _greedy(m, allowed, rel)
    if method == "hungarian":
        rows, cols = linear_sum_assignment(np.where(allowed, -m, 0.0))
        return _as_pairs([(i, j) for i, j in zip(rows, cols, strict=True) if allowed[i, j]])
    raise CorrelationError(f"method must be 'greedy' or 'hungarian', got {method!r}")


def effective_span(phi, rtol: float = 0.1) -> np.ndarray:
    """Orthonormal basis of the directions a shape set really spans (n_dof, k <= n_modes).

    The columns are scaled to unit norm; singular directions below ``rtol``
    times the largest singular value are left out, so that nearly collinear
    shapes (e.g. two poles of one mode) count as one direction and do not
    lend a span their round-off.
    """
    a = _shapes(phi, "shapes")
    a = a / np.sqrt(_norms(a, "shapes"))
    u, s, _ = np.linalg.svd(a, full_matrices=False)
    return u[:, s >= rtol * s[0]]


def subspace_mac(phi_a, phi_b, rtol: float = 0.1) -> float:
    """cos^2 of the largest principal angle between the spans of two shape sets.

    For one mode on each side it is their MAC. For a close pair against a
    close pair it is 1 when the two test shapes span the same plane as the
    two model shapes, however each side mixes them; with spans of different
    dimension the smaller is compared with its projection onto the larger.
    Each span is :func:`effective_span` (directions below ``rtol`` of the
    largest singular value of the unit-normed shapes are left out).

    Parameters
    ----------
    phi_a : (n_dof, k_a) or (n_dof,) array
    phi_b : (n_dof, k_b) or (n_dof,) array
        Shapes at the same DOFs (complex allowed).
    rtol : float
        Relative singular-value threshold of the spans.

    Returns
    -------
    float in [0, 1]
    """
    a, b = _shapes(phi_a, "phi_a"), _shapes(phi_b, "phi_b")
    _same_dofs(a, b, "phi_a", "phi_b")
    qa, qb = effective_span(a, rtol), effective_span(b, rtol)
    s = np.linalg.svd(qa.conj().T @ qb, compute_uv=False)
    return float(min(1.0, s.min() ** 2))


def close_groups(freq, close: float = 0.01) -> list[list[int]]:
    """Indices of modes chained by relative frequency gaps <= ``close`` (each group sorted by frequency).

    Returns
    -------
    list of lists of int
        Every index once; groups in increasing frequency.
    """
    f = np.asarray(freq, float)
    order = np.argsort(f, kind="stable")
    groups: list[list[int]] = []
    for k in order:
        if groups and f[k] - f[groups[-1][-1]] <= close * f[groups[-1][-1]]:
            groups[-1].append(int(k))
        else:
            groups.append([int(k)])
    return groups


def _neighbours(f: np.ndarray, close: float) -> list[np.ndarray]:
    """Per mode, the modes of the same side within ``close`` (relative) of it, itself included."""
    return [np.flatnonzero(np.abs(f - fk) <= close * fk) for fk in f]


def _onto_span(v: np.ndarray, basis: np.ndarray) -> float:
    """cos^2 of the angle between vector ``v`` and the span of the orthonormal ``basis``."""
    v = v / np.linalg.norm(v)
    return float(min(1.0, np.sum(np.abs(basis.conj().T @ v) ** 2)))


def close_mode_scores(f_test, phi_test, f_model, phi_model, close: float = 0.01) -> np.ndarray:
    """Shape agreement of every test mode with every model mode, close modes as spans, (n_t, n_m).

    ``score[i, j]`` is the largest of: the MAC of the two shapes; cos^2 of
    the angle of test shape i to the span of the model modes within
    ``close`` of model mode j; cos^2 of model shape j to the span of the
    test modes within ``close`` of test mode i. Isolated modes score their
    MAC; a member of a close pair scores high against either member of the
    other side's pair however each side mixes the two, and a single mode
    against a pair as well.
    """
    ft, fm = _freqs(f_test, "f_test"), _freqs(f_model, "f_model")
    a, b = _shapes(phi_test, "phi_test"), _shapes(phi_model, "phi_model")
    score = mac(a, b)
    span_m = [effective_span(b[:, n]) if len(n) > 1 else None for n in _neighbours(fm, close)]
    span_t = [effective_span(a[:, n]) if len(n) > 1 else None for n in _neighbours(ft, close)]
    for i in range(len(ft)):
        for j in range(len(fm)):
            if span_m[j] is not None:
                score[i, j] = max(score[i, j], _onto_span(a[:, i], span_m[j]))
            if span_t[i] is not None:
                score[i, j] = max(score[i, j], _onto_span(b[:, j], span_t[i]))
    return score


#: why a mode stays unpaired (:class:`Pairing`)
NO_PARTNER, MAC_LOW, CLAIMED = "no partner in window", "MAC below threshold", "claimed by a closer partner"


@dataclass
class Pairing:
    """One-to-one pairing of test and model modes, with the reason each unpaired mode is unpaired.

    Attributes
    ----------
    pairs : (n_pairs, 2) int array
        ``(test_index, model_index)``, sorted by test index.
    score : (n_pairs,) array
        The shape score each pair was admitted with (:func:`close_mode_scores`).
    test_reason, model_reason : lists of str
        Per test / model mode: "" when paired, else :data:`NO_PARTNER`,
        :data:`MAC_LOW` or :data:`CLAIMED` followed by the details
        (best score, the partner that took the mode's candidate).
    """

    pairs: np.ndarray
    score: np.ndarray
    test_reason: list = field(default_factory=list)
    model_reason: list = field(default_factory=list)


def _reasons(n, allowed, window, score, partner_of, other_partner, mac_min, names):
    """Reason per mode of one side (rows of the matrices) that it stays unpaired."""
    out = []
    for i in range(n):
        if partner_of.get(i) is not None:
            out.append("")
        elif not window[i].any():
            out.append(NO_PARTNER)
        elif not allowed[i].any():
            j = int(np.argmax(np.where(window[i], score[i], -1.0)))
            out.append(f"{MAC_LOW} ({score[i, j]:.2f} < {mac_min:g} with {names(j)})")
        else:
            taken = [f"{names(j)} paired with {other_partner(j)}" for j in np.flatnonzero(allowed[i])]
            out.append(f"{CLAIMED} ({'; '.join(taken)})")
    return out


def pair_modes_global(f_test, phi_test, f_model, phi_model, *, mac_min: float = 0.6, freq_window: float = 0.2,
                      close: float = 0.01, test_tags=None, model_tags=None) -> Pairing:
    """Pair test and model modes one-to-one over the whole band; say why any mode stays unpaired.

    1. A test and a model mode are candidates when the model frequency lies
       within ``freq_window`` of the test frequency.
    2. A candidate is admissible unless the shapes say it is another mode:
       :func:`close_mode_scores` ``>= mac_min`` (the MAC for isolated modes,
       the angle to the other side's close-mode span for close modes).
    3. Among admissible pairs, the one-to-one set (``linear_sum_assignment``)
       with the most pairs is taken; among those, the greatest total of
       score + MAC - (relative frequency error / ``freq_window``)^2. So a mode
       identified on both sides within the window is paired whenever its
       partner is not needed by another mode, and the two members of a
       close pair present on both sides both pair (in frequency order when
       the shapes are mixed alike).

    Parameters
    ----------
    f_test, phi_test, f_model, phi_model
        As in :func:`pair_modes`.
    mac_min, freq_window : float
        Least score of a pair; largest relative frequency difference.
    close : float
        Relative gap within which modes of one side count as close.
    test_tags, model_tags : sequences of str, optional
        Names used in the reasons (default ``T<k>``/``P<k>``, 1-based).

    Returns
    -------
    Pairing
    """
    from scipy.optimize import linear_sum_assignment

    ft, fm = _freqs(f_test, "f_test"), _freqs(f_model, "f_model")
    a, b = _shapes(phi_test, "phi_test"), _shapes(phi_model, "phi_model")
    if a.shape[1] != len(ft) or b.shape[1] != len(fm):
        raise CorrelationError(f"{len(ft)} test and {len(fm)} model frequencies but shapes give "
                               f"{a.shape[1]} and {b.shape[1]} modes")
    if not 0 <= mac_min <= 1:
        raise CorrelationError(f"mac_min must lie in [0, 1], got {mac_min!r}")
    window = _in_window(ft, fm, freq_window)
    m = mac(a, b)
    score = close_mode_scores(ft, a, fm, b, close)
    allowed = window & (score >= mac_min)
    rel = np.abs(fm[None, :] - ft[:, None]) / ft[:, None]
    # 10: one pair more outweighs any score; the squared error keeps a close pair in frequency order
    gain = np.where(allowed, 10.0 + score + m - (rel / freq_window) ** 2, 0.0)
    rows, cols = linear_sum_assignment(-gain)
    pairs = sorted((int(i), int(j)) for i, j in zip(rows, cols, strict=True) if allowed[i, j])
    t_name = (lambda i: test_tags[i]) if test_tags is not None else (lambda i: f"T{i + 1}")
    m_name = (lambda j: model_tags[j]) if model_tags is not None else (lambda j: f"P{j + 1}")
    of_t, of_m = dict(pairs), {j: i for i, j in pairs}
    return Pairing(_as_pairs(pairs), np.array([score[i, j] for i, j in pairs], float),
                   _reasons(len(ft), allowed, window, score, of_t, lambda j: t_name(of_m[j]), mac_min, m_name),
                   _reasons(len(fm), allowed.T, window.T, score.T, of_m, lambda i: m_name(of_t[i]), mac_min,
                            t_name))


def pair_mode_groups(f_test, phi_test, f_model, phi_model, *, mac_min: float = 0.6, freq_window: float = 0.2,
                     close: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Pairs and scores of :func:`pair_modes_global` (kept for callers of the earlier group pairing).

    Returns
    -------
    pairs : (n_pairs, 2) int array
        ``(test_index, model_index)``, sorted by test index.
    score : (n_pairs,) array
        The shape score of each pair (:func:`close_mode_scores`).
    """
    p = pair_modes_global(f_test, phi_test, f_model, phi_model, mac_min=mac_min, freq_window=freq_window,
                          close=close)
    return p.pairs, p.score


def pair_frequencies(f_test, f_model, *, freq_window: float = 0.2) -> np.ndarray:
    """Pair test and model modes one-to-one by frequency alone.

    For peaks found before shapes exist. Repeatedly takes the closest
    remaining pair (relative difference) within ``freq_window``.

    Returns
    -------
    (n_pairs, 2) int array
        Rows ``(test_index, model_index)``, sorted by test index.
    """
    ft, fm = _freqs(f_test, "f_test"), _freqs(f_model, "f_model")
    rel = np.abs(fm[None, :] - ft[:, None]) / ft[:, None]
    return _greedy(-rel, _in_window(ft, fm, freq_window), np.abs(fm[None, :] - ft[:, None]))


def frequency_error(f_model, f_test) -> np.ndarray | float:
    """Relative frequency error in percent, ``100 (f_model - f_test) / f_test``."""
    fm, ft = np.asarray(f_model, float), np.asarray(f_test, float)
    if np.any(ft <= 0):
        raise CorrelationError("test frequencies must be > 0 Hz to give a relative error")
    err = 100.0 * (fm - ft) / ft
    return float(err) if err.ndim == 0 else err


# ---------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------
TABLE_COLUMNS = ["tag", "test_mode", "test_freq_hz", "test_damping", "model_mode", "model_freq_hz",
                 "error_percent", "mac"]


def _tag(tags, i: int) -> str:
    if tags is None:
        return f"T{i}"
    if isinstance(tags, Mapping):
        return str(tags.get(i, f"T{i}"))
    return str(tags[i])


def paired_table(test_freq, test_damping, model_freq, pairs, mac_matrix=None,
                 tags: Sequence[str] | Mapping[int, str] | None = None) -> pd.DataFrame:
    """Table of paired modes.

    Parameters
    ----------
    test_freq : (n_t,) array
        Test frequencies, Hz.
    test_damping : (n_t,) array or None
        Test damping ratios (fractions); None gives NaN.
    model_freq : (n_m,) array
        Model frequencies, Hz.
    pairs : (n_pairs, 2) int array
        ``(test_index, model_index)`` rows, as from :func:`pair_modes`.
    mac_matrix : (n_t, n_m) array, optional
        MAC of test against model; None gives NaN.
    tags : sequence (one per test mode) or mapping {test_index: tag}, optional
        Names of the test modes; default ``"T<test_index>"``.

    Returns
    -------
    pandas.DataFrame
        Columns tag, test_mode, test_freq_hz, test_damping, model_mode,
        model_freq_hz, error_percent, mac; one row per pair, by test
        frequency. ``test_mode`` and ``model_mode`` are 0-based indices
        into the inputs.
    """
    import pandas as pd

    ft = np.atleast_1d(np.asarray(test_freq, float))
    fm = np.atleast_1d(np.asarray(model_freq, float))
    zt = np.full(len(ft), np.nan) if test_damping is None else np.atleast_1d(np.asarray(test_damping, float))
    if len(zt) != len(ft):
        raise CorrelationError(f"{len(ft)} test frequencies but {len(zt)} damping values")
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    if len(pairs) and (pairs[:, 0].max() >= len(ft) or pairs[:, 1].max() >= len(fm) or pairs.min() < 0):
        raise CorrelationError("a pair indexes past the test or model modes")
    if tags is not None and not isinstance(tags, Mapping) and len(tags) != len(ft):
        raise CorrelationError(f"tags must give one name per test mode ({len(ft)}), got {len(tags)}")
    m = None if mac_matrix is None else np.asarray(mac_matrix, float)
    if m is not None and m.shape != (len(ft), len(fm)):
        raise CorrelationError(f"mac_matrix has shape {m.shape}, expected ({len(ft)}, {len(fm)})")
    rows = []
    for i, j in pairs:
        rows.append({"tag": _tag(tags, i), "test_mode": int(i), "test_freq_hz": ft[i], "test_damping": zt[i],
                     "model_mode": int(j), "model_freq_hz": fm[j], "error_percent": frequency_error(fm[j], ft[i]),
                     "mac": np.nan if m is None else m[i, j]})
    table = pd.DataFrame(rows, columns=TABLE_COLUMNS)
    return table.sort_values("test_freq_hz", kind="stable").reset_index(drop=True)


def correlate_modes(f_test, phi_test, f_model, phi_model, *, test_damping=None, tags=None,
                    mac_min: float = 0.6, freq_window: float = 0.2, method: str = "greedy") -> pd.DataFrame:
    """MAC, pairing and paired table in one call (see :func:`pair_modes`, :func:`paired_table`)."""
    pairs = pair_modes(f_test, phi_test, f_model, phi_model, mac_min=mac_min, freq_window=freq_window,
                       method=method)
    return paired_table(f_test, test_damping, f_model, pairs, mac(phi_test, phi_model), tags)


# ---------------------------------------------------------------------------
# FRF wrappers
# ---------------------------------------------------------------------------
def _aligned(test: FRF, model: FRF, units: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Data of both FRFs on the DOFs of ``test`` (model selected and sign-corrected)."""
    if not isinstance(test, FRF) or not isinstance(model, FRF):
        raise CorrelationError("expected two FRF objects")
    if test.kind != model.kind:
        raise KindError(f"cannot compare a {test.kind} with a {model.kind}: convert one with to_kind()")
    if units and test.units != model.units:
        raise KindError(f"cannot compare amplitudes of FRFs in {test.units} and {model.units} units")
    if not test.same_grid(model):
        raise GridError(f"frequency grids differ ({test!r} against {model!r}): resample one explicitly")
    return test.data, model.sel(test.outputs, test.inputs).data


def frac_frf(test: FRF, model: FRF) -> pd.DataFrame:
    """FRAC of every channel of ``test`` against the same DOFs of ``model``.

    Returns a DataFrame, outputs by inputs (labels of ``test``).
    """
    import pandas as pd

    a, b = _aligned(test, model)
    return pd.DataFrame(frac(a, b), index=test.outputs.labels, columns=test.inputs.labels)


def csac_frf(test: FRF, model: FRF, input=0) -> np.ndarray:
    """CSAC per line (n_f,) over the outputs of ``test`` for one input (label or index)."""
    a, b = _aligned(test, model)
    return csac(a, b, _input_index(test, input))


def csf_frf(test: FRF, model: FRF, input=0) -> np.ndarray:
    """CSF per line (n_f,) over the outputs of ``test`` for one input (label or index)."""
    a, b = _aligned(test, model, units=True)
    return csf(a, b, _input_index(test, input))


def _input_index(frf: FRF, which) -> int:
    if isinstance(which, (int, np.integer)):
        return int(which)
    return int(frf.inputs.locate([which])[0][0])
