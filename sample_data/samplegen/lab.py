"""What the test adds to the truth: instrumentation errors and the H1 estimate.

- :func:`draw_sensor`, :func:`draw_impact`: mass, position and orientation
  error of an accelerometer; position error and tilt of a hammer impact.
- :func:`h1_estimate`: the H1 FRF and coherence estimated from simulated
  averages (force and response spectra per hit, with hit-strength scatter,
  force-channel noise, response noise floor, an incoherent response part and
  calibration bias). The exponential window is in the truth FRFs (evaluated
  at ``s = i w + sigma``, :func:`window_sigma`).

Sizes and reasons: ``docs/sample_data.md``.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

ERRORS = {
    "sensor_mass_g": (15.0, 40.0),          # per triaxial accelerometer (with its block), uniform, per test
    "sensor_position_mm": 2.0,              # std per component (clipped at 3 std)
    "sensor_orientation_deg": (1.0, 4.0),   # rotation angle, uniform, about a random axis
    "calibration": 0.02,                    # per channel sensitivity factor 1 + U(-c, +c)
    "hammer_calibration": 0.02,             # force transducer, one factor per test
    "impact_position_mm": 3.0,              # std per component (clipped at 3 std)
    "hammer_tilt_deg": (1.0, 5.0),          # tilt angle, uniform, about an axis normal to the nominal direction
}
H1 = {
    "n_averages": 5,          # hits per impact point
    "record_s": 4.0,          # record length (0.25 Hz lines)
    "window_end": 0.25,       # exponential window on the response: value at the end of the record
    "pulse_ms": 3.0,          # half-sine hammer pulse (soft tip): first spectral zero at 1.5 / pulse = 500 Hz
    "hit_scatter": 0.15,      # std of the hit strength / its mean
    "input_noise": 0.01,      # force-channel noise std / the force spectrum at 0 Hz
    "output_floor": 1e-4,     # response noise std / (the channel's largest |H| x the force spectrum at 0 Hz)
    "low_f_hz": 2.0,          # the response floor rises by (low_f / (f + 0.5))^2 below about this
    "incoherent": 0.015,      # per hit: response part not coherent with the force (rattle, hit-point scatter)
}


def window_sigma(spec: dict = H1) -> float:
    """Decay rate (1/s) of the exponential window: ``exp(-sigma T) = window_end``."""
    return float(np.log(1.0 / spec["window_end"]) / spec["record_s"])


def _rotation(rng: np.random.Generator, lo_deg: float, hi_deg: float, normal_to=None):
    """A rotation by U(lo, hi) degrees about a random axis (normal to ``normal_to`` if given)."""
    axis = rng.standard_normal(3)
    if normal_to is not None:
        n = np.asarray(normal_to, float) / np.linalg.norm(normal_to)
        axis = axis - (axis @ n) * n
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(lo_deg, hi_deg)
    rv = np.deg2rad(angle) * axis
    return Rotation.from_rotvec(rv).as_matrix(), angle, np.rad2deg(rv)


def _offset(rng: np.random.Generator, std_mm: float) -> np.ndarray:
    return np.clip(rng.standard_normal(3) * std_mm, -3 * std_mm, 3 * std_mm) * 1e-3


def draw_sensor(rng: np.random.Generator, node: int, group: str, attach: int, nominal, errors=ERRORS) -> dict:
    """One accelerometer as mounted: mass (kg), true position (m) and orientation (3x3, true = Q @ nominal)."""
    mass = rng.uniform(*errors["sensor_mass_g"]) * 1e-3
    dp = _offset(rng, errors["sensor_position_mm"])
    Q, angle, rv = _rotation(rng, *errors["sensor_orientation_deg"])
    return {"node": int(node), "group": group, "attach": int(attach), "mass_kg": float(mass),
            "nominal": np.asarray(nominal, float), "position": np.asarray(nominal, float) + dp,
            "Q": Q, "record": {"node": int(node), "group": group, "mass_g": round(mass * 1e3, 3),
                               "position_error_mm": np.round(dp * 1e3, 3).tolist(),
                               "orientation_error_deg": round(float(angle), 3),
                               "rotation_vector_deg": np.round(rv, 3).tolist()}}


def draw_impact(rng: np.random.Generator, label: str, nominal, direction, errors=ERRORS) -> dict:
    """One impact as hit: true position (m) and force direction (unit vector)."""
    dp = _offset(rng, errors["impact_position_mm"])
    Q, angle, _ = _rotation(rng, *errors["hammer_tilt_deg"], normal_to=direction)
    d = Q @ np.asarray(direction, float)
    return {"position": np.asarray(nominal, float) + dp, "direction": d,
            "record": {"label": label, "position_error_mm": np.round(dp * 1e3, 3).tolist(),
                       "tilt_deg": round(float(angle), 3), "direction_true": np.round(d, 6).tolist()}}


def draw_calibration(rng: np.random.Generator, n: int, size: float) -> np.ndarray:
    """Sensitivity factors ``1 + U(-size, +size)``."""
    return 1.0 + rng.uniform(-size, size, n)


def pulse_spectrum(freq, pulse_s: float) -> np.ndarray:
    """Amplitude spectrum of a half-sine pulse of duration ``pulse_s``, 1 at 0 Hz."""
    x = 2 * np.asarray(freq, float) * pulse_s
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.cos(np.pi * x / 2) / (1 - x ** 2)
    return np.where(np.isclose(x, 1.0), np.pi / 4, p)


def h1_estimate(A: np.ndarray, freq, rng: np.random.Generator, cal_out, cal_in: float, spec: dict = H1):
    """H1 FRF and coherence from ``n_averages`` simulated hits per input.

    For hit a of input j: force ``F = s_a P(f)`` (hit strength ``s_a``),
    measured force ``c_f (F + n_f)``, measured response
    ``c_o (A F (1 + e_a) + n_o)`` with ``e_a`` the incoherent part and
    ``n_o`` the channel's noise floor. Then ``H1 = sum Y F* / sum |F|^2``
    and ``coh = |sum Y F*|^2 / (sum |F|^2 sum |Y|^2)``.

    Returns ``(H1, coherence)``, both (n_f, n_out, n_in).
    """
    n_avg, (n_f, n_o, n_i) = spec["n_averages"], A.shape
    P = pulse_spectrum(freq, spec["pulse_ms"] * 1e-3)
    floor = spec["output_floor"] * np.abs(A).max(axis=(0, 2))                    # per output channel
    lowf = 1.0 + (spec["low_f_hz"] / (np.asarray(freq) + 0.5)) ** 2
    cal_out = np.asarray(cal_out, float)
    H = np.empty(A.shape, complex)
    coh = np.empty(A.shape)

    def cn(*shape):
        return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)

    for j in range(n_i):
        hits = np.clip(1.0 + spec["hit_scatter"] * rng.standard_normal(n_avg), 0.3, None)
        F = hits[:, None] * P[None, :]                                            # (n_avg, n_f)
        Fm = cal_in * (F + spec["input_noise"] * cn(n_avg, n_f))
        X = A[None, :, :, j] * F[..., None] * (1 + spec["incoherent"] * cn(n_avg, n_f, n_o))
        Y = cal_out * (X + floor[None, None, :] * lowf[None, :, None] * cn(n_avg, n_f, n_o))
        Syf = np.sum(Y * np.conj(Fm)[..., None], axis=0)
        Sff = np.sum(np.abs(Fm) ** 2, axis=0)
        Syy = np.sum(np.abs(Y) ** 2, axis=0)
        H[:, :, j] = Syf / Sff[:, None]
        coh[:, :, j] = np.abs(Syf) ** 2 / (Sff[:, None] * Syy)
    return H, np.clip(coh, 0.0, 1.0)
