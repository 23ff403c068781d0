"""Modal identification from measured or predicted FRFs: pLSCF poles, automatic selection, LSFD shapes.

The two modes of a closed-form 2-DOF chain (:func:`hybridfbsm.frf.frf_example`),
against its eigenvalues:

>>> import numpy as np
>>> from hybridfbsm.frf import frf_example
>>> est = identify_modes(frf_example(), band=(2, 60))
>>> M, K = np.diag([1.0, 0.5]), np.array([[1.5e4, -5e3], [-5e3, 5e3]])
>>> f_exact = np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real) / (2 * np.pi)
>>> bool(np.allclose(est.frequency_hz, np.sort(f_exact), rtol=1e-3))
True

``est.to_frame()`` lists the modes, ``est.diagram.plot(ax)`` draws the
stabilisation diagram, ``est.to_modal_model()`` gives a
:class:`~hybridfbsm.modal.ModalModel` and ``write_shapes(est, "fit.uff")``
writes UFF 55 (or ``"fit.csv"``: table and shapes).

The steps and the selection rules are described in docs/modal_id.md.
"""
from __future__ import annotations

import numpy as np

from hybridfbsm.errors import FormatError, GridError
from hybridfbsm.frf import FRF, KIND_POWER

from .estimate import ModalEstimate
from .lscf import MAX_REFERENCES, OrderPoles, poles_by_order
from .lsfd import lsfd, mpc, mpd
from .selection import SelectionRules, select_poles, weak_poles
from .stabilisation import Criteria, StabilisationDiagram, stabilise

__all__ = ["identify", "identify_modes", "identify_file", "modal_rows", "write_shapes", "ModalEstimate",
           "StabilisationDiagram", "Criteria", "SelectionRules", "OrderPoles", "equation_weights",
           "default_max_order", "contribution", "poles_data", "merge_modes"]


def default_max_order(n_in: int) -> int:
    """Default highest polynomial order: about 320 poles at the top order, between 10 and 60 orders."""
    return int(min(60, max(10, np.ceil(320 / max(n_in, 1)))))


def equation_weights(data: np.ndarray, coherence: np.ndarray | None = None,
                     noise_var: np.ndarray | None = None) -> np.ndarray:
    """Real weights (n_f, n_out) of the pLSCF equation errors per line and output.

    Parameters
    ----------
    data : (n_f, n_out, n_in) complex array
    coherence : (n_f, n_out, n_in) array, optional
        Ordinary coherence; the FRF variance is taken as
        (1 - g^2) / g^2 |H|^2 (g clipped to 0.01-0.9999).
    noise_var : (n_f, n_out) or (n_f, n_out, n_in) array, optional
        Variance of the FRF estimate (takes precedence over coherence).

    Returns
    -------
    (n_f, n_out) array
        1 / sqrt(mean variance over the inputs) when a variance is known,
        else 1 / rms of each output over the band (so that every output
        counts alike).
    """
    if noise_var is None and coherence is not None:
        g2 = np.clip(coherence, 1e-4, 0.9999)
        noise_var = (1 - g2) / g2 * np.abs(data) ** 2
    if noise_var is not None:
        var = np.asarray(noise_var, float)
        var = var.mean(axis=2) if var.ndim == 3 else var
        if var.shape != data.shape[:2]:
            raise GridError(f"noise variance has shape {var.shape}; expected {data.shape[:2]} (lines, outputs)")
        floor = 1e-12 * max(float(np.nanmax(var)), 1e-300)
        return 1 / np.sqrt(np.maximum(var, floor))
    rms = np.sqrt(np.mean(np.abs(data) ** 2, axis=(0, 2)))
    rms[rms == 0] = 1.0
    return np.broadcast_to(1 / rms, data.shape[:2]).copy()


def identify(freq, data, *, power: int = 0, max_order: int | None = None, min_order: int = 1,
             band=None, weights=None, criteria: Criteria = Criteria(), rules: SelectionRules = SelectionRules(),
             residuals: bool = True, where: str = "FRF") -> ModalEstimate:
    """Identify modes from FRF arrays (the array-level API).

    Parameters
    ----------
    freq : (n_f,) array
        Frequencies in Hz (> 0).
    data : (n_f, n_out, n_in) complex array
    power : int
        Receptance power of the data: 0 receptance, 1 mobility, 2 accelerance.
    max_order, min_order : int
        Polynomial orders of the diagram (default max: :func:`default_max_order`).
    band : (lo_hz, hi_hz), optional
        Poles outside it are dropped (default: the data's span).
    weights : (n_f, n) array, optional
        Equation weights per line and output of the pole fit (the data's
        outputs, or its inputs when :func:`poles_data` transposes it);
        default :func:`equation_weights`.
    criteria : Criteria
        Stabilisation tolerances.
    rules : SelectionRules
        Automatic selection rules.
    residuals : bool
        Fit upper and lower residuals in the LSFD step.
    where : str
        Name used in error messages.

    Returns
    -------
    ModalEstimate
    """
    freq = np.asarray(freq, float)
    data = np.asarray(data, np.complex128)
    _check(freq, data, where)
    pole_data = poles_data(data)
    n_in = pole_data.shape[2]
    max_order = default_max_order(min(n_in, MAX_REFERENCES)) if max_order is None else int(max_order)
    if not 1 <= min_order <= max_order:
        raise ValueError(f"{where}: model orders {min_order}..{max_order} are not a valid range (1 <= min <= max)")
    band = (freq[0], freq[-1]) if band is None else (float(band[0]), float(band[1]))
    w = equation_weights(pole_data) if weights is None else np.asarray(weights, float)
    if w.shape != pole_data.shape[:2]:
        raise GridError(f"{where}: weights have shape {w.shape}; expected {pole_data.shape[:2]} (lines, outputs of "
                        "the pole fit)")
    with np.errstate(divide="ignore", invalid="ignore"):
        orders = poles_by_order(freq, pole_data, w, range(min_order, max_order + 1), band)
    diagram = stabilise(orders, criteria)
    chosen = select_poles(diagram, rules)
    diagram.selected_hz = chosen.freq_hz
    diagram.indicator = (freq, np.abs(data).sum(axis=(1, 2)))
    fit = lsfd(freq, data, chosen.poles, power=power, upper=residuals, lower=residuals)
    weak = contribution(freq, data, chosen.poles, fit.residues, power,
                        per_reference=rules.contribution_per_reference) < rules.min_contribution
    if weak.any():
        chosen = chosen.take(~weak)
        fit = lsfd(freq, data, chosen.poles, power=power, upper=residuals, lower=residuals)
    chosen, fit = _drop_cancelling(freq, data, chosen, fit, power, rules.max_contribution, residuals)
    longer = fit.shapes if data.shape[1] >= data.shape[2] else fit.participation
    why = weak_poles(chosen, mpc(longer), rules)
    dropped = [{"frequency_hz": float(chosen.freq_hz[k]), "damping": float(chosen.damping[k]),
                "n_orders": int(chosen.n_orders[k]), "mpc": float(mpc(longer)[k]), "reason": r, "weak": True}
               for k, r in enumerate(why) if r]
    if dropped:
        chosen = chosen.take(np.array([not r for r in why]))
        fit = lsfd(freq, data, chosen.poles, power=power, upper=residuals, lower=residuals)
        longer = fit.shapes if data.shape[1] >= data.shape[2] else fit.participation
    diagram.selected_hz = chosen.freq_hz
    return ModalEstimate(frequency_hz=chosen.freq_hz, damping=chosen.damping, poles=chosen.poles,
                         shapes=fit.shapes, participation=fit.participation, mpc=mpc(longer),
                         mpd=mpd(longer), residues=fit.residues, upper_residual=fit.upper_residual,
                         lower_residual=fit.lower_residual, cluster_size=chosen.n_members, diagram=diagram,
                         extra={"weak_poles": dropped} if dropped else {})


def _drop_cancelling(freq, data, chosen, fit, power, limit, residuals):
    """Drop, one at a time, a mode of a cancelling near-coincident set, refitting.

    A mode counts when its contribution exceeds ``limit`` and another mode
    lies within a quarter of its half-power half-width (0.25 zeta f): two
    poles that close get large residues of opposite sign. Of those, the one
    with the fewest cluster members goes (ties: the largest contribution).
    An isolated mode is never dropped here (on phase-distorted data a real
    mode's contribution can exceed the limit).
    """
    while len(chosen.poles) > 1:
        c = contribution(freq, data, chosen.poles, fit.residues, power)
        f, z = chosen.freq_hz, chosen.damping
        gap = np.abs(f[:, None] - f[None, :]) + np.diag(np.full(len(f), np.inf))
        near = gap.min(axis=1) <= 0.25 * z * f  # a neighbour within a quarter of the half-power half-width
        over = np.flatnonzero((c > limit) & near)
        if not len(over):
            break
        worst = over[np.lexsort((-c[over], chosen.n_members[over]))[0]]
        chosen = chosen.take(np.arange(len(chosen.poles)) != worst)
        fit = lsfd(freq, data, chosen.poles, power=power, upper=residuals, lower=residuals)
    return chosen, fit


def poles_data(data: np.ndarray) -> np.ndarray:
    """The FRF matrix the poles are fitted on: the data, or its transpose when it has more inputs than outputs.

    The matrix-fraction model needs at least as many outputs as references;
    by reciprocity H^T has the same poles, so a row of a roving-hammer test
    (1 output x many inputs) is fitted as many outputs x 1 reference.
    """
    return data if data.shape[1] >= data.shape[2] else data.transpose(0, 2, 1)


def contribution(freq, data, poles, residues, power: int, per_reference: bool = False) -> np.ndarray:
    """Peak response of each mode's own term relative to the measured response at its frequency (-).

    ``||(j w_d)^q A_r / (j w_d - lambda_r)||_F / ||H(f_r)||_F`` with H on the
    line nearest to the mode; a pole with a small value is a mathematical
    pole that the fit needs little of.

    With ``per_reference`` the ratio is taken per reference (per input
    column, or per output row when the data has more inputs than outputs,
    as in :func:`poles_data`) and the largest one is returned: a mode that
    only one reference excites is then judged against that reference's
    response, not against the (possibly much larger) response of the other
    references to a neighbouring mode. On the sample's assembly test the
    axial mode near 208 Hz, excited by the axial hammer only, has 0.17 over
    the whole matrix but 0.36 in the axial column.
    """
    out = np.zeros(len(poles))
    long_axis = 0 if data.shape[1] >= data.shape[2] else 1
    for r, lam in enumerate(poles):
        jw = 1j * lam.imag
        k = np.argmin(np.abs(freq - lam.imag / (2 * np.pi)))
        own = residues[r] * jw ** power / (jw - lam)
        if per_reference:
            ref = np.linalg.norm(data[k], axis=long_axis)
            mine = np.linalg.norm(own, axis=long_axis)
            ratio = np.divide(mine, ref, out=np.full(len(ref), np.inf), where=ref > 0)
            out[r] = ratio.max()
            continue
        ref = np.linalg.norm(data[k])
        out[r] = np.linalg.norm(own) / ref if ref > 0 else np.inf
    return out


def _check(freq, data, where):
    if data.ndim != 3 or data.shape[0] != len(freq):
        raise GridError(f"{where}: data must be (n_f, n_out, n_in) with n_f = {len(freq)}, got {data.shape}")
    if len(freq) < 8:
        raise GridError(f"{where}: {len(freq)} lines in the band; modal identification needs at least 8")
    if np.any(freq <= 0):
        raise GridError(f"{where}: line at {freq[freq <= 0][0]:g} Hz; identification needs lines above 0 Hz")
    bad = ~np.isfinite(data)
    if bad.any():
        f, o, i = np.argwhere(bad)[0]
        raise FormatError(f"{where}: non-finite FRF value at {freq[f]:g} Hz (output {o}, input {i}); "
                          "identification needs every FRF column complete")


def identify_modes(frf: FRF, band=None, max_order: int | None = None, *, min_order: int = 1,
                   weighting: str = "auto", noise_var=None, criteria: Criteria = Criteria(),
                   rules: SelectionRules = SelectionRules(), residuals: bool = True,
                   window_decay: float = 0.0) -> ModalEstimate:
    """Identify the modes of an FRF object in a band.

    Parameters
    ----------
    frf : FRF
        Any kind; the 0 Hz line is dropped.
    band : (lo_hz, hi_hz), optional
        Frequency band (default: all lines).
    max_order, min_order : int
        Polynomial orders of the stabilisation diagram.
    weighting : {"auto", "coherence", "noise", "rms", "none"}
        "auto": the noise variance if given, else the coherence if the FRF
        has one, else per-output rms normalisation.
    noise_var : (n_f, n_out, n_in) array, optional
        Variance of the FRF on the band's lines above 0 Hz ((n_f, n_out) is
        accepted when n_out >= n_in).
    criteria, rules, residuals
        As for :func:`identify`.
    window_decay : float
        Decay rate (1/s) of an exponential window on the measured responses; the damping it
        adds is taken out of the modes (:meth:`ModalEstimate.window_corrected`). 0: none.

    Returns
    -------
    ModalEstimate
        With ``outputs``, ``inputs``, ``kind`` and ``source`` of the FRF.
    """
    lo, hi = (None, None) if band is None else band
    sub = frf.band(lo, hi)
    keep = sub.freq > 0
    where = frf.source or repr(frf)
    if not keep.any():
        raise GridError(f"{where}: no line above 0 Hz in the band")
    data, freq = sub.data[keep], sub.freq[keep]
    coh = None if sub.coherence is None else sub.coherence[keep]
    if data.shape[1] < data.shape[2]:  # the poles are fitted on H^T (see poles_data)
        coh = None if coh is None else coh.transpose(0, 2, 1)
        noise_var = None if noise_var is None or np.ndim(noise_var) != 3 else np.transpose(noise_var, (0, 2, 1))
    weights = _weights(weighting, poles_data(data), coh, noise_var, where)
    est = identify(freq, data, power=KIND_POWER[frf.kind], max_order=max_order, min_order=min_order,
                   band=(freq[0], freq[-1]), weights=weights, criteria=criteria, rules=rules,
                   residuals=residuals, where=where)
    if window_decay:
        est = est.window_corrected(window_decay)
    return est.with_dofs(frf.outputs, frf.inputs, frf.kind, frf.units, frf.source)


def _weights(weighting, data, coh, noise_var, where):
    if weighting not in ("auto", "coherence", "noise", "rms", "none"):
        raise ValueError(f"weighting {weighting!r}: expected auto, coherence, noise, rms or none")
    if weighting == "none":
        return np.ones(data.shape[:2])
    if weighting == "coherence" and coh is None:
        raise FormatError(f"{where}: weighting='coherence' but the FRF carries no coherence")
    if weighting == "noise" and noise_var is None:
        raise ValueError(f"{where}: weighting='noise' needs noise_var")
    if weighting == "rms":
        return equation_weights(data)
    if weighting == "coherence":
        return equation_weights(data, coherence=coh)
    return equation_weights(data, coherence=coh, noise_var=noise_var)


def merge_modes(frf: FRF, main: ModalEstimate, other: ModalEstimate, band=None,
                freq_tol: float = 0.01) -> ModalEstimate:
    """``main``'s modes plus those of ``other`` that ``main`` lacks, refitted together on ``frf``.

    For two identifications of the same structure with different reference
    sets (e.g. a prediction at the test's inputs and at every hub
    direction): the modes of ``other`` are matched one-to-one with those of
    ``main`` within ``freq_tol`` (relative), nearest pairs first, and an
    unmatched mode of ``other`` is added. One-to-one, so that a close pair
    that ``other`` resolves but ``main`` finds only half of (one pole) is
    completed rather than taken as present. The shapes, participations and
    residuals of all modes are then one LSFD fit of ``frf`` (the data of
    ``main``) with the merged poles; the diagram is ``main``'s.

    Parameters
    ----------
    frf : FRF
        The FRF ``main`` was identified from.
    main, other : ModalEstimate
    band : (lo_hz, hi_hz), optional
        The band ``main`` was identified in (default all lines; 0 Hz is dropped).
    freq_tol : float
        Relative frequency within which two modes count as the same.

    Returns
    -------
    ModalEstimate
        Modes by increasing frequency; ``extra["added_from_other"]`` holds
        the frequencies (Hz) taken from ``other``.
    """
    new = _unmatched(main.frequency_hz, other.frequency_hz, freq_tol)
    if not new:
        return main
    poles = np.concatenate([main.poles, other.poles[new]])
    order = np.argsort(np.abs(poles), kind="stable")
    poles = poles[order]
    size = np.concatenate([main.cluster_size, other.cluster_size[new]])[order]
    sub = frf.band(*(band if band is not None else (None, None)))
    keep = sub.freq > 0
    freq, data = sub.freq[keep], sub.data[keep]
    fit = lsfd(freq, data, poles, power=KIND_POWER[frf.kind])
    longer = fit.shapes if data.shape[1] >= data.shape[2] else fit.participation
    if main.diagram is not None:
        main.diagram.selected_hz = np.abs(poles) / (2 * np.pi)
    est = ModalEstimate(frequency_hz=np.abs(poles) / (2 * np.pi), damping=-poles.real / np.abs(poles), poles=poles,
                        shapes=fit.shapes, participation=fit.participation, mpc=mpc(longer), mpd=mpd(longer),
                        residues=fit.residues, upper_residual=fit.upper_residual, lower_residual=fit.lower_residual,
                        cluster_size=size, diagram=main.diagram,
                        extra={**main.extra, "added_from_other": [float(other.frequency_hz[k]) for k in new]})
    return est.with_dofs(frf.outputs, frf.inputs, frf.kind, frf.units, frf.source)


def _unmatched(f_main, f_other, freq_tol: float) -> list[int]:
    """Indices of ``f_other`` left over by a one-to-one, nearest-first match with ``f_main`` within ``freq_tol``."""
    gap = np.abs(f_other[:, None] - f_main[None, :]) / np.maximum(f_other[:, None], 1e-300)
    used_o, used_m = set(), set()
    for k in np.argsort(gap, axis=None, kind="stable"):
        o, m = np.unravel_index(k, gap.shape)
        if gap[o, m] > freq_tol:
            break
        if o not in used_o and m not in used_m:
            used_o.add(int(o))
            used_m.add(int(m))
    return [k for k in range(len(f_other)) if k not in used_o]


def identify_file(path, band=None, **options) -> ModalEstimate:
    """Read an FRF file (UFF, CSV, HDF5) and identify its modes (``options`` as for :func:`identify_modes`)."""
    from hybridfbsm import importers

    frf = importers.read(path, band=None if band is None else tuple(band))
    return identify_modes(frf, band=band, **options)


def modal_rows(path, band=None, plot=None, **options) -> list[dict]:
    """The modes of an FRF file as rows for the ``hybridfbsm modal`` command.

    Parameters
    ----------
    path : path-like
        FRF file.
    band : (lo_hz, hi_hz), optional
    plot : path-like, optional
        Write the stabilisation diagram to this image file.
    **options
        As for :func:`identify_modes`.

    Returns
    -------
    list of dict
        One per mode: ``mode, frequency_hz, damping, mpc, mpd_deg, cluster_size``
        and ``participation`` magnitude per input label.
    """
    est = identify_file(path, band=band, **options)
    if plot is not None:
        est.diagram.save(plot)
    return est.rows()


def write_shapes(estimate: ModalEstimate, path, scaling: str = "auto") -> None:
    """Write identified modes as UFF 55 (``.uff``/``.unv``) or a modal table + shapes CSV (``.csv``).

    Parameters
    ----------
    estimate : ModalEstimate
    path : path-like
    scaling : {"auto", "mass", "unit"}
        "mass": mass-normalised real shapes (needs a driving point);
        "unit": shapes scaled to a largest component of 1 (modal mass not
        known); "auto": "mass" when a driving point exists, else "unit".
    """
    from hybridfbsm import importers

    importers.write_modal(estimate.to_modal_model(scaling=scaling), path)
