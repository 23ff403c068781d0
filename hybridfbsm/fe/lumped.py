"""Lumped items: point masses with inertia, springs and dampers, rigid offsets.

All functions return plain 6x6 or 12x12 arrays in the global frame, DOF order
per node ``[ux, uy, uz, rx, ry, rz]``.

A *rigid offset* joins a point P that sits at ``r = P - N`` from a node N:
small motion of P is ``u_P = u_N + theta_N x r``, ``theta_P = theta_N``,
i.e. ``q_P = offset_transform(r) @ q_N``. An item at P (a mass whose centre
is off the node, a bearing seat below the axis, a hub off the shaft) is then
put on the node as ``T^T X T``.
"""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError

AXES = ("x", "y", "z", "rx", "ry", "rz")


def skew(r) -> np.ndarray:
    """Matrix S with ``S @ a = r x a``."""
    x, y, z = np.asarray(r, float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def offset_transform(r) -> np.ndarray:
    """6x6 rigid-link map from a node's DOFs to a point at offset ``r``.

    ``u_P = u_N + theta_N x r = u_N - skew(r) theta_N``.
    """
    T = np.eye(6)
    T[:3, 3:] = -skew(r)
    return T


def point_mass(m: float, inertia=(0.0, 0.0, 0.0), offset=None) -> np.ndarray:
    """6x6 mass matrix of a rigid body attached to a node.

    Parameters
    ----------
    m : float
        Mass (kg).
    inertia : 3 values or (3, 3) array
        Inertia about the body's centre of mass (kg m^2): principal values
        (Jx, Jy, Jz) along the global axes, or a full symmetric tensor.
    offset : (3,) array, optional
        Position of the centre of mass relative to the node (m). The result
        then contains the parallel-axis and coupling terms.
    """
    J = np.asarray(inertia, float)
    J = np.diag(J) if J.shape == (3,) else J
    if J.shape != (3, 3) or not np.allclose(J, J.T):
        raise ConfigError(f"inertia must be 3 values or a symmetric 3x3 tensor, got {inertia!r}")
    if m < 0 or np.any(np.linalg.eigvalsh(J) < -1e-12 * max(1.0, abs(J).max())):
        raise ConfigError(f"mass {m!r} and inertia {inertia!r} must be non-negative")
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[3:, 3:] = J
    if offset is not None:
        T = offset_transform(offset)
        M = T.T @ M @ T
    return M


def spin_gyroscopic(polar: float, axis: int = 0) -> np.ndarray:
    """6x6 gyroscopic matrix per unit spin of a rigid body spinning about the global ``axis``.

    A body of polar moment ``polar`` (kg m^2) spinning at Omega about +x has
    ``M_y = J_d theta_y'' + polar Omega theta_z'``, ``M_z = J_d theta_z'' -
    polar Omega theta_y'`` (Euler's law for the tilted spin axis; Lalanne &
    Ferraris 1998, eq. 1.13), i.e. ``G[ry, rz] = polar = -G[rz, ry]``.
    A rigid offset does not change it (the rotations of the body are the
    node's).
    """
    G = np.zeros((6, 6))
    a, b = 3 + (axis + 1) % 3, 3 + (axis + 2) % 3
    G[a, b], G[b, a] = polar, -polar
    return G


def diagonal6(values: dict | list | tuple | np.ndarray | float, what: str = "stiffness") -> np.ndarray:
    """6x6 matrix from per-direction values.

    ``values`` may be a dict such as ``{"y": 1e7, "z": 1e7}`` (keys from
    x, y, z, rx, ry, rz), a list of six values, or a full (6, 6) matrix
    (real or complex) that is returned as is.
    """
    if isinstance(values, dict):
        out = np.zeros((6, 6), complex)
        for key, v in values.items():
            k = str(key).lower()
            if k not in AXES:
                raise ConfigError(f"{what}: unknown direction {key!r}; expected one of {', '.join(AXES)}")
            out[AXES.index(k), AXES.index(k)] = v
        return out
    a = np.asarray(values)
    if a.shape == (6,):
        return np.diag(a.astype(complex))
    if a.shape == (3,):
        return np.diag(np.concatenate([a, np.zeros(3)]).astype(complex))
    if a.shape == (6, 6):
        return a.astype(complex)
    raise ConfigError(f"{what} must be a dict of directions, 3 or 6 values, or a 6x6 matrix; got shape {a.shape}")


def spring_pair(k6: np.ndarray) -> np.ndarray:
    """12x12 matrix of a connector between two coincident points.

    Force on point a is ``k (u_a - u_b)``; ``k6`` may be complex (its
    imaginary part is a hysteretic stiffness).
    """
    k6 = np.asarray(k6)
    return np.block([[k6, -k6], [-k6, k6]])


def connector_matrix(k6: np.ndarray, offset_a=None, offset_b=None, grounded: bool = False) -> np.ndarray:
    """Matrix of a spring/damper, with optional rigid offsets to its ends.

    Parameters
    ----------
    k6 : (6, 6) array
        Connector matrix at the connection point (stiffness, or damping).
    offset_a, offset_b : (3,) arrays, optional
        Connection point relative to node a / node b.
    grounded : bool
        True: one node to ground (6x6 result); False: two nodes (12x12).
    """
    Ta = offset_transform(offset_a) if offset_a is not None else np.eye(6)
    if grounded:
        return Ta.T @ k6 @ Ta
    Tb = offset_transform(offset_b) if offset_b is not None else np.eye(6)
    T = np.block([[Ta, np.zeros((6, 6))], [np.zeros((6, 6)), Tb]])
    return T.T @ spring_pair(k6) @ T
