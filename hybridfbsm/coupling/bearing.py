"""A bearing as a typed hand-off: where it sits on the shaft and what it is.

:class:`BearingSpec` is what a shaft model (:func:`hybridfbsm.shaftline.connectors`)
says about one bearing: the shaft node it acts on, the spring point and its
rigid offset from that node, the complex 6x6 stiffness and the viscous 6x6
damping at the spring point (constant, tabulated on a grid, or a callable of
frequency) and the directions it acts in. :meth:`Connector.from_bearing
<hybridfbsm.coupling.Connector.from_bearing>` turns it, with the hull-side
DOFs at the spring point, into a coupling connector.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..dofs import AXES, Dof
from ..errors import ConfigError, GridError
from ..fe.lumped import offset_transform

Matrix6 = np.ndarray | Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class BearingSpec:
    """One bearing of a shaft model, in the shaft model's (global) frame.

    Parameters
    ----------
    name : str
    node : tuple of Dof
        The six DOFs (+X .. +RZ, with the shaft's group) of the node the
        bearing acts on.
    position : (3,) array
        The spring point (m).
    offset : (3,) array
        Spring point minus node position (m); zero for a bearing on its node.
        The spring point moves with the node rigidly:
        ``u_P = u_N + theta_N x offset``.
    stiffness : (6, 6) or (n_f, 6, 6) complex array, or callable
        Dynamic stiffness at the spring point (N/m, N m/rad, cross terms
        allowed; the imaginary part is a hysteretic loss). A callable takes
        frequencies (Hz, (n_f,)) and returns (n_f, 6, 6).
    damping : (6, 6) or (n_f, 6, 6) real array, or callable
        Viscous damping at the spring point (N s/m, N m s/rad).
    freq : (n_f,) array, optional
        Grid (Hz) of tabulated ``stiffness``/``damping`` (with a leading
        frequency axis).
    directions : tuple of str
        Active directions at the spring point, e.g. ``("Y", "Z")``: the
        rows and columns of the 6x6 matrices that are not all zero. The
        connector joins these.
    """

    name: str
    node: tuple
    position: np.ndarray
    offset: np.ndarray
    stiffness: Matrix6
    damping: Matrix6
    directions: tuple
    freq: np.ndarray | None = None

    def __post_init__(self):
        if len(self.node) != 6 or [d.axis for d in self.node] != list(range(6)):
            raise ConfigError(f"bearing {self.name!r}: node must be the six DOFs +X .. +RZ of one node")
        object.__setattr__(self, "position", np.asarray(self.position, float).reshape(3))
        object.__setattr__(self, "offset", np.asarray(self.offset, float).reshape(3))
        dirs = tuple(str(d).upper().lstrip("+") for d in self.directions)
        if not dirs or any(d not in AXES for d in dirs):
            raise ConfigError(f"bearing {self.name!r}: directions {self.directions!r} must be among {AXES}")
        object.__setattr__(self, "directions", dirs)

    @property
    def node_id(self) -> int:
        """Node number of the shaft node."""
        return self.node[0].node

    @property
    def axes(self) -> list[int]:
        """Active directions as axis numbers 0..5 (x, y, z, rx, ry, rz)."""
        return [AXES.index(d) for d in self.directions]

    @property
    def frequency_dependent(self) -> bool:
        """True when the stiffness or damping changes with frequency."""
        return self.freq is not None or callable(self.stiffness) or callable(self.damping)

    def dofs_at(self, node: int, group: str) -> list[Dof]:
        """The active directions as DOFs of another node (e.g. the hull's seat).

        Parameters
        ----------
        node : int
            The node id.
        group : str
            Its group (substructure), e.g. "hull".
        """
        return [Dof(node, a, 1, group) for a in self.axes]

    def matrices(self, freq: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping at the spring point.

        Parameters
        ----------
        freq : (n_f,) array, optional
            Hz; where a callable matrix is evaluated (unless the spec has
            its own grid :attr:`freq`).

        Returns
        -------
        K, C : (6, 6) or (n_f, 6, 6) complex arrays
            With a leading axis on :meth:`grid` when frequency-dependent.
        """
        grid = self.grid(freq)
        out = []
        for what, x in (("stiffness", self.stiffness), ("damping", self.damping)):
            x = np.asarray(x(grid) if callable(x) else x, complex)
            if x.ndim == 2 and x.shape == (6, 6) or x.ndim == 3 and grid is not None and x.shape == (len(grid), 6, 6):
                out.append(x)
                continue
            n = "n_f" if grid is None else len(grid)
            raise ConfigError(f"bearing {self.name!r}: {what} has shape {x.shape}; expected (6, 6) or ({n}, 6, 6) "
                              "on its frequency grid")
        return out[0], out[1]

    def grid(self, freq: np.ndarray | None = None) -> np.ndarray | None:
        """The grid (Hz) the matrices are given on: :attr:`freq`, else ``freq`` when a matrix is a callable.

        Parameters
        ----------
        freq : (n_f,) array, optional
            The coupling grid (Hz), needed when a matrix is a callable.
        """
        if self.freq is not None:
            return np.asarray(self.freq, float)
        if callable(self.stiffness) or callable(self.damping):
            if freq is None:
                raise GridError(f"bearing {self.name!r}: its matrices are functions of frequency; give freq (Hz)")
            return np.asarray(freq, float)
        return None

    def transform(self) -> np.ndarray:
        """(k, 6) map from the node's six DOFs to the active directions at the spring point."""
        return offset_transform(self.offset)[self.axes]
