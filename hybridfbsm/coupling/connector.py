"""Connectors: elastic or rigid joints between substructure DOFs."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..dofs import AXES, Dof
from ..errors import ConfigError, GridError, KindError
from ..frf import FRF, check_grid
from .bearing import BearingSpec
from .sources import _match_lines


@dataclass(frozen=True, eq=False)
class Connector:
    """An elastic or rigid joint between DOFs of two substructures.

    Row ``r`` joins ``dofs_a[r]`` to ``dofs_b[r]`` (global frame; their
    relative motion is ``u_a - u_b``). The impedance (dynamic stiffness)
    is ``Z = K + j w C`` over the rows, given in one of these forms:

    * per direction: ``stiffness`` (N/m, N m/rad; may be complex for a loss
      factor, ``inf`` for a rigid direction) and ``damping`` (N s/m), each a
      scalar or one value per row;
    * full matrices with cross terms: ``stiffness`` and/or ``damping`` of
      shape (k, k);
    * a complex impedance ``matrix`` (k, k);
    * frequency-dependent: any of the above with a leading frequency axis,
      (n_f,), (n_f, k) or (n_f, k, k), on the grid ``freq`` (Hz);
    * a measured connector FRF ``frf``: the k x k compliance of the element
      between its ends (receptance, mobility or accelerance, SI, rows and
      columns in the order of the connector rows); Z is its inverse per line.

    ``rigid=True`` makes every row rigid (LM-FBS). Zero stiffness leaves a
    direction unjoined.

    A side may reach the joint through a rigid link (a spring point off its
    node): ``transform_b`` (k, len(dofs_b)) maps the DOFs ``dofs_b`` to the
    motion of the rows, so the relative motion is ``T_a u_a - T_b u_b``
    (identity when None; :meth:`from_bearing` sets it from the offset).

    Parameters
    ----------
    name : str
    dofs_a, dofs_b : sequences of DOF labels or Dof
        Equal length (one per row) unless a transform is given, e.g.
        ``["hull/101:+X", "hull/101:+Y"]`` and ``["shaft/7:+X", "shaft/7:+Y"]``.
    stiffness, damping, rigid, matrix, frf, freq : see above.
    points : tuple, optional
        ``(sub_a, point_a, sub_b, point_b, directions, tol)``: a connector
        located by positions (m) instead of DOFs; set by :meth:`at_points`.
    transform_a, transform_b : (k, n_a), (k, n_b) arrays, optional
        Row motions from each side's DOFs (rigid offsets).

    Examples
    --------
    >>> import numpy as np
    >>> c = Connector("stern", ["hull/6:+Y", "hull/6:+Z"], ["shaft/3:+Y", "shaft/3:+Z"], stiffness=1.1e7)
    >>> c.size, c.is_diagonal
    (2, True)
    >>> c.impedance(np.array([10.0])).real
    array([[11000000., 11000000.]])
    """

    name: str
    dofs_a: tuple = ()
    dofs_b: tuple = ()
    stiffness: object = 0.0
    damping: object = 0.0
    rigid: bool = False
    matrix: object = None
    frf: FRF | None = None
    freq: object = None
    points: tuple | None = None  # (sub_a, point_a, sub_b, point_b, directions, tol), see at_points
    transform_a: np.ndarray | None = None
    transform_b: np.ndarray | None = None

    def __post_init__(self):
        a = tuple(Dof.parse(d) for d in self.dofs_a)
        b = tuple(Dof.parse(d) for d in self.dofs_b)
        object.__setattr__(self, "dofs_a", a)
        object.__setattr__(self, "dofs_b", b)
        if self.points is None:
            k = []
            for side, dofs, T in (("a", a, self.transform_a), ("b", b, self.transform_b)):
                if T is None:
                    k.append(len(dofs))
                    continue
                T = np.asarray(T, float)
                if T.ndim != 2 or T.shape[1] != len(dofs):
                    raise ConfigError(f"connector {self.name!r}: transform_{side} {T.shape} must have one column "
                                      f"per DOF of side {side} ({len(dofs)})")
                object.__setattr__(self, f"transform_{side}", T)
                k.append(T.shape[0])
            if k[0] != k[1] or not k[0]:
                raise ConfigError(f"connector {self.name!r}: sides a ({k[0]} rows) and b ({k[1]} rows) must be "
                                  "non-empty and of equal length")
        if self.freq is not None:
            object.__setattr__(self, "freq", check_grid(np.asarray(self.freq, float), where=f"connector {self.name}"))
        if self.frf is not None and self.matrix is not None:
            raise ConfigError(f"connector {self.name!r}: give matrix or frf, not both")

    @classmethod
    def at_points(cls, name: str, a: tuple, b: tuple, directions="XYZ", tol: float = 1e-3, **kw) -> Connector:
        """Connector located by positions: ``a=("hull", (x, y, z))``, ``b=("shaft", (x, y, z))``.

        The nodes nearest to the points (global frame, within ``tol`` m)
        are found when the connector joins an :class:`Assembly`.

        Parameters
        ----------
        name : str
        a, b : (str, (3,) sequence)
            Substructure name and point (m, global frame) of each side.
        directions : str or sequence of str
            Directions joined, e.g. "XYZ".
        tol : float
            Largest distance (m) from a point to its node.
        **kw
            The impedance fields (``stiffness``, ``damping``, ``rigid``, ...).
        """
        return cls(name, points=(a[0], tuple(a[1]), b[0], tuple(b[1]), directions, float(tol)), **kw)

    @classmethod
    def from_bearing(cls, spec: BearingSpec, hull_dofs, freq=None) -> Connector:
        """The connector of a bearing: ``spec``'s shaft node to ``hull_dofs`` at the spring point.

        The rows are the bearing's active directions at its spring point.
        Side a is the hull (one DOF per active direction, in
        ``spec.directions`` order, at the spring point); side b is the shaft
        node, reached through the rigid offset (``transform_b``) when the
        spring point is off the node. The impedance is the bearing's 6x6
        stiffness and damping restricted to the active directions, cross
        terms included. A bearing on its node with a diagonal matrix gives the
        plain per-direction form.

        Parameters
        ----------
        spec : BearingSpec
        hull_dofs : sequence of Dof or labels
            Hull DOFs (global frame, with the hull's group), one per active direction.
        freq : (n_f,) array, optional
            Grid (Hz) on which callable matrices are evaluated.
        """
        hull = [Dof.parse(d) for d in ([hull_dofs] if isinstance(hull_dofs, (str, Dof)) else hull_dofs)]
        axes = spec.axes
        if len(hull) != len(axes):
            raise ConfigError(f"bearing {spec.name!r}: {len(hull)} hull DOFs for its {len(axes)} directions "
                              f"{list(spec.directions)}")
        for d, a in zip(hull, axes, strict=True):
            if d.axis != a:
                raise ConfigError(f"bearing {spec.name!r}: hull DOF {d.full_label} does not match direction "
                                  f"{AXES[a]} (give them in the order {list(spec.directions)})")
        grid = spec.grid(freq)
        K, C = spec.matrices(grid)
        K, C = K[..., axes, :][..., axes], C[..., axes, :][..., axes]
        if grid is not None:  # both on the grid, so that the connector sees one frequency axis
            K, C = (np.broadcast_to(x, (len(grid),) + x.shape[-2:]).copy() for x in (K, C))
        T = spec.transform()
        used = np.flatnonzero(np.any(T != 0, axis=0))
        on_node = not np.any(spec.offset)
        shaft = [spec.node[a] for a in axes] if on_node else [spec.node[j] for j in used]
        kw = dict(freq=grid, transform_b=None if on_node else T[:, used])
        eye = np.eye(len(axes), dtype=bool)
        if all(np.all(x[..., ~eye] == 0) for x in (K, C)):
            kw.update(stiffness=np.diagonal(K, axis1=-2, axis2=-1).copy(),
                      damping=np.diagonal(C, axis1=-2, axis2=-1).real.copy())
        else:
            kw.update(stiffness=K, damping=C.real)
        return cls(spec.name, tuple(hull), tuple(shaft), **kw)

    @property
    def size(self) -> int:
        """Number of rows (joined directions)."""
        return len(self.dofs_a) if self.transform_a is None else self.transform_a.shape[0]

    def terms(self, side: str) -> list[list[tuple[Dof, float]]]:
        """Per row, the (DOF, weight) pairs whose sum is the row's motion on ``side`` ("a" or "b").

        Parameters
        ----------
        side : {"a", "b"}
        """
        dofs, T = (self.dofs_a, self.transform_a) if side == "a" else (self.dofs_b, self.transform_b)
        if T is None:
            return [[(d, 1.0)] for d in dofs]
        return [[(dofs[j], float(T[r, j])) for j in np.flatnonzero(T[r])] for r in range(T.shape[0])]

    def row_labels(self, side: str) -> list[str]:
        """Per row, its motion on ``side`` ("a" or "b") as text: ``"shaft/2:+Y"``, or a sum of weighted DOFs.

        A spring point off its node reaches the row through the rigid offset,
        e.g. ``"shaft/2:+Y + 0.05 shaft/2:+RX"`` (weights in m for rotations).

        Parameters
        ----------
        side : {"a", "b"}
        """
        out = []
        for terms in self.terms(side):
            parts = []
            for d, w in terms:
                text = d.full_label if abs(w) == 1.0 else f"{abs(w):.6g} {d.full_label}"
                parts.append(("- " if w < 0 else "+ ") + text if parts else ("-" if w < 0 else "") + text)
            out.append(" ".join(parts) if parts else "0")
        return out

    def row_directions(self, signed: bool = False) -> list[str]:
        """The direction ("X" .. "RZ") of each row: side a's DOF, else side b's, else the row number.

        The one naming of a connector's rows (``"name:direction"`` in the
        force tables, the report and the uncertainty results). A bearing
        connector (:meth:`from_bearing`) has side a one hull DOF per row in
        the bearing's directions at its spring point, so the rows are named
        by those directions whatever the offset. ``signed=True`` keeps the
        DOF's sign ("+X", "-Z").

        Parameters
        ----------
        signed : bool
            Keep the DOF's sign.
        """
        for dofs, T in ((self.dofs_a, self.transform_a), (self.dofs_b, self.transform_b)):
            if T is None:
                return [d.direction if signed else AXES[d.axis] for d in dofs]
        return [str(r) for r in range(self.size)]

    def rows_of(self, directions) -> list[int]:
        """Row numbers for row numbers or direction names (``"Y"``, ``"+RZ"``, matched on side a).

        Parameters
        ----------
        directions : iterable of int or str
            0-based row numbers or direction names.
        """
        out = []
        for d in directions:
            if isinstance(d, str) and self.transform_a is not None:
                raise ConfigError(f"connector {self.name!r}: side a has a transform; give rows by number")
            if isinstance(d, str):
                name = d.strip().upper().lstrip("+-")
                hits = [r for r, x in enumerate(self.dofs_a) if AXES[x.axis] == name]
                if not hits:
                    raise ConfigError(f"connector {self.name!r} has no row in direction {d!r}; its rows are "
                                      f"{[x.direction for x in self.dofs_a]}")
                out += hits
            else:
                out.append(int(d))
        return out

    @property
    def is_diagonal(self) -> bool:
        """True for the per-direction form (no cross terms)."""
        if self.rigid:
            return True
        if self.matrix is not None or self.frf is not None:
            return False
        full_ndim = 3 if self.freq is not None else 2
        return all(np.ndim(x) < full_ndim for x in (self.stiffness, self.damping))

    def rigid_rows(self) -> np.ndarray:
        """(k,) bool: rows that are rigid (rigid=True, or infinite stiffness at every line)."""
        if self.rigid:
            return np.ones(self.size, bool)
        if not self.is_diagonal:
            return np.zeros(self.size, bool)
        ks = np.asarray(self.stiffness)
        inf = np.isinf(ks.real)
        if self.freq is not None and inf.ndim >= 1:
            inf = inf.all(axis=0)
        return np.broadcast_to(inf, (self.size,)).copy()

    def _on_grid(self, x, freq, lines, name):
        """A frequency-dependent array (leading axis on self.freq) taken on ``freq``."""
        x = np.asarray(x)
        if self.freq is None or x.ndim == 0:
            return x
        if x.shape[0] != len(self.freq):
            raise GridError(f"connector {self.name!r}: {name} has {x.shape[0]} rows but its freq has "
                            f"{len(self.freq)} lines")
        if lines is not None:
            return x[lines]
        flat = x.reshape(len(self.freq), -1)
        if freq[0] < self.freq[0] - 1e-9 or freq[-1] > self.freq[-1] + 1e-9:
            raise GridError(f"connector {self.name!r}: its {self.freq[0]:g}-{self.freq[-1]:g} Hz data do not "
                            f"cover the coupling grid {freq[0]:g}-{freq[-1]:g} Hz")
        out = np.stack([np.interp(freq, self.freq, c.real) + 1j * np.interp(freq, self.freq, c.imag)
                        for c in flat.T.astype(complex)], axis=1)
        return out.reshape((len(freq),) + x.shape[1:])

    def impedance(self, freq: np.ndarray, resample: bool = False) -> np.ndarray:
        """Impedance on the coupling grid: (n_f, k) diagonal or (n_f, k, k) full (N/m).

        Rigid rows hold 0 (see :meth:`rigid_rows`).

        Parameters
        ----------
        freq : (n_f,) array
            The coupling grid (Hz).
        resample : bool
            Interpolate a tabulated impedance onto ``freq`` when its lines do
            not include it (else a GridError).
        """
        freq = np.asarray(freq, float)
        w = 2 * np.pi * freq
        k = self.size
        n_f = len(freq)
        lines = None
        grid = self.frf.freq if self.frf is not None else self.freq
        if grid is not None:
            lines = _match_lines(grid, freq)
            if lines is None and not resample:
                raise GridError(f"connector {self.name!r}: its frequency lines do not include the coupling grid "
                                f"({len(freq)} lines {freq[0]:g}-{freq[-1]:g} Hz); pass resample=True to "
                                "interpolate")
        if self.rigid:
            return np.zeros((n_f, k), complex)
        if self.frf is not None:
            return self._frf_impedance(freq, lines)
        if self.matrix is not None:
            Zm = self._on_grid(self.matrix, freq, lines, "matrix").astype(complex)
            if Zm.shape[-2:] != (k, k):
                raise ConfigError(f"connector {self.name!r}: matrix must be ({k}, {k}), got {Zm.shape}")
            return np.broadcast_to(Zm, (n_f, k, k)).copy()
        if self.is_diagonal:
            Kd, Cd = self.per_direction(freq, resample)
            return np.where(np.isinf(Kd.real), 0.0, Kd) + 1j * w[:, None] * Cd
        K = self._on_grid(self.stiffness, freq, lines, "stiffness")
        Cm = self._on_grid(self.damping, freq, lines, "damping")
        full = []
        for x in (K, Cm):
            x = np.asarray(x)
            lead = x.ndim == 3 or (self.freq is None and x.ndim == 2)
            if not lead:  # scalar or per-direction part of a full connector
                if x.ndim == 0:
                    x = x * np.eye(k)
                elif self.freq is not None and x.ndim == 1:
                    x = x[:, None, None] * np.eye(k)
                else:
                    x = x[..., :, None] * np.eye(k)
            try:
                full.append(np.broadcast_to(x, (n_f, k, k)).astype(complex))
            except ValueError:
                raise ConfigError(f"connector {self.name!r}: stiffness {np.shape(self.stiffness)} / damping "
                                  f"{np.shape(self.damping)} do not fit {k} rows") from None
        if np.any(np.isinf(full[0].real)):
            raise ConfigError(f"connector {self.name!r}: infinite stiffness is allowed in the per-direction form only")
        return full[0] + 1j * w[:, None, None] * full[1]

    def per_direction(self, freq: np.ndarray, resample: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping per row on the grid, (n_f, k) each (per-direction form only).

        Parameters
        ----------
        freq : (n_f,) array
            The coupling grid (Hz).
        resample : bool
            Interpolate tabulated values onto ``freq`` when its lines do not
            include it (else a GridError).
        """
        if not self.is_diagonal or self.rigid:
            raise ConfigError(f"connector {self.name!r} is not in the per-direction form")
        freq = np.asarray(freq, float)
        lines = None if self.freq is None else _match_lines(self.freq, freq)
        if self.freq is not None and lines is None and not resample:
            raise GridError(f"connector {self.name!r}: its frequency lines do not include the coupling grid; "
                            "pass resample=True to interpolate")
        out = []
        for name, x in (("stiffness", self.stiffness), ("damping", self.damping)):
            x = np.asarray(self._on_grid(x, freq, lines, name))
            if self.freq is not None and x.ndim == 1:
                x = x[:, None]
            try:
                out.append(np.broadcast_to(x, (len(freq), self.size)).astype(complex))
            except ValueError:
                raise ConfigError(f"connector {self.name!r}: {name} of shape {np.shape(x)} does not fit "
                                  f"{self.size} rows") from None
        inf = np.isinf(out[0].real)
        partly = np.flatnonzero(inf.any(axis=0) & ~inf.all(axis=0))
        if len(partly):  # a row is rigid on every line or on none; 0 on the others would unjoin it silently
            r = int(partly[0])
            line = int(np.flatnonzero(~inf[:, r])[0])
            raise ConfigError(f"connector {self.name!r}: stiffness of row {r} ({self.dofs_a[r].direction}) is "
                              f"infinite on some lines but {out[0][line, r].real:g} N/m at {freq[line]:g} Hz; "
                              "a row is rigid on every line or on none")
        return out[0], out[1]

    def _frf_impedance(self, freq, lines):
        f = self.frf
        k = self.size
        if f.shape[1:] != (k, k):
            raise ConfigError(f"connector {self.name!r}: its FRF must be {k} x {k}, got {f.shape[1:]}")
        if f.units != "SI":
            raise KindError(f"connector {self.name!r}: its FRF has unknown units; convert it to SI first")
        frf = replace(f, freq=f.freq[lines], data=f.data[lines], coherence=None) if lines is not None \
            else f.resample(freq)
        y = frf.to_kind("receptance").data
        try:
            return np.linalg.inv(y)
        except np.linalg.LinAlgError:
            bad = next(j for j in range(len(y)) if not _solvable(y[j]))
            raise GridError(f"connector {self.name!r}: its compliance FRF is singular at {frf.freq[bad]:g} Hz "
                            "(cannot invert it to an impedance)") from None


def _solvable(A: np.ndarray) -> bool:
    try:
        np.linalg.solve(A, np.ones(A.shape[0], complex))
    except np.linalg.LinAlgError:
        return False
    return True
