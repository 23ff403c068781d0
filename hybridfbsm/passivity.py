"""Passivity checks of power-flow lines (the ``operate`` and ``power`` stages; docs/operating.md).

A passive structure cannot give out net active power. With a passive shaft
model and bearings (the FE model and bearing damping are passive by
construction), the power a force injects, ``P_in``, and the power it sends
into the hull, ``P_hull``, are then >= 0 at every line. A line where either
is negative can only come from non-passive measured hull FRFs (noise at low
frequency, a wrong sign or calibration); its bearing power shares are not
meaningful and are left out of the path shares.

Two checks:

* :func:`negative_power`: ``P < -rtol |S|``, ``|S|`` the magnitude of the
  complex power at the excitation (``1/2 w |F^H u|``). ``P / |S|`` is the power
  factor, ``cos(phi)``; round-off in the coupled solve is about 1e-12 of
  ``|S|``, so :data:`RTOL` = 1e-6 flags no passive line while any measurable
  power returned by the data (a phase error of more than 0.06 mdeg from
  quadrature) counts.
* :func:`hull_passivity`: the smallest eigenvalue of the Hermitian part
  ``(Y + Y^H) / 2`` of the hull's driving-point mobility matrix at the
  bearing seats (virtual points), relative to its largest absolute eigenvalue;
  below ``-rtol`` the measured hull data are non-passive there (for some force
  on the seats the hull would give out power). Linear interpolation of the
  FRFs between two passive lines stays passive, so the check is the same on
  the measured grid and on the order lines.
"""
from __future__ import annotations

import numpy as np

#: relative tolerance of both checks (round-off is ~1e-12; see the module docstring)
RTOL = 1e-6


def negative_power(power, scale, rtol: float = RTOL) -> np.ndarray:
    """True where ``power < -rtol |scale|`` (W; NaN lines are False).

    Parameters
    ----------
    power : array of float
        Active power (W), e.g. injected or into the hull.
    scale : array of float
        The magnitude of the complex power at the excitation (W), same shape.
    rtol : float
        Relative tolerance (power factor).
    """
    power, scale = np.asarray(power, float), np.abs(np.asarray(scale, float))
    with np.errstate(invalid="ignore"):
        return np.isfinite(power) & (power < -rtol * scale)


def hull_passivity(Y) -> np.ndarray:
    """Smallest eigenvalue of the Hermitian part of each line's mobility matrix over its largest |eigenvalue|.

    Parameters
    ----------
    Y : (n_f, n, n) complex
        Driving-point mobility matrix (m/s per N; the same DOFs as rows and columns).

    Returns
    -------
    (n_f,) float
        In [-1, 1]; >= 0 on a passive line, < -:data:`RTOL` non-passive. NaN where ``Y`` is not finite.
    """
    Y = np.asarray(Y, complex)
    out = np.full(len(Y), np.nan)
    ok = np.isfinite(Y).all(axis=(1, 2))
    if ok.any():
        h = 0.5 * (Y[ok] + np.conj(np.swapaxes(Y[ok], 1, 2)))
        ev = np.linalg.eigvalsh(h)
        top = np.abs(ev).max(axis=1)
        out[ok] = np.divide(ev[:, 0], top, out=np.zeros(len(top)), where=top > 0)
    return out


def span(values) -> str:
    """``"120-198"``: the first and last of sorted numbers (``:g``); one number alone as itself; "" for none."""
    v = [float(x) for x in values]
    if not v:
        return ""
    return f"{v[0]:g}" if len(v) == 1 else f"{v[0]:g}-{v[-1]:g}"


__all__ = ["RTOL", "negative_power", "hull_passivity", "span"]
