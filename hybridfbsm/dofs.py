"""Degrees of freedom: a node and a signed direction, and tables of them.

A :class:`Dof` keeps structured fields (node, axis, sign, group, coordinates);
the label ``"101:+X"`` is only rendered for people and parsed at the boundary.
Axes are 0..5 for X, Y, Z, RX, RY, RZ. Two DOFs that differ only in sign are
the same physical coordinate; selecting one from a table that stores the
other flips the sign of the data.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import DofMismatchError

AXES = ("X", "Y", "Z", "RX", "RY", "RZ")
_LABEL = re.compile(r"^\s*(?:(?P<group>[^/:\s]+)/)?(?P<node>-?\d+)\s*:\s*(?P<sign>[+-]?)(?P<axis>R?[XYZ])\s*$",
                    re.IGNORECASE)


@dataclass(frozen=True)
class Dof:
    """One degree of freedom.

    Parameters
    ----------
    node : int
        Node number (0 and negative numbers are allowed: lab files use them).
    axis : int
        0..5 for X, Y, Z, RX, RY, RZ.
    sign : int
        +1 or -1: the positive or negative direction of the axis.
    group : str
        Substructure name ("" when not set).
    coord : tuple of float or None
        Position in metres (not part of equality).
    """

    node: int
    axis: int
    sign: int = 1
    group: str = ""
    coord: tuple | None = field(default=None, compare=False)

    def __post_init__(self):
        if self.axis not in range(6):
            raise DofMismatchError(f"DOF axis must be 0..5 (X..RZ), got {self.axis!r} at node {self.node}")
        if self.sign not in (1, -1):
            raise DofMismatchError(f"DOF sign must be +1 or -1, got {self.sign!r} at node {self.node}")
        object.__setattr__(self, "node", int(self.node))

    @classmethod
    def parse(cls, text: str | Dof, group: str | None = None) -> Dof:
        """Parse ``"101:+X"``, ``"101:RZ"`` or ``"hull/101:-Y"``.

        Parameters
        ----------
        text : str or Dof
            The label (a Dof is returned as it is).
        group : str, optional
            Group (substructure) given to a label without one.
        """
        if isinstance(text, Dof):
            return text
        m = _LABEL.match(str(text))
        if not m:
            raise DofMismatchError(f"cannot read DOF label {text!r}: expected 'node:dir' such as '101:+X' or '7:-RZ'")
        axis = AXES.index(m["axis"].upper())
        g = m["group"] or (group or "")
        return cls(int(m["node"]), axis, -1 if m["sign"] == "-" else 1, g)

    @classmethod
    def from_uff(cls, node: int, code: int, group: str = "") -> Dof:
        """Build from a UFF node and direction code (+-1..6; 0 is not a direction).

        Parameters
        ----------
        node : int
            UFF node number.
        code : int
            UFF direction code: +-1, 2, 3 for X, Y, Z and +-4, 5, 6 for RX, RY, RZ.
        group : str
            Group (substructure) of the DOF.
        """
        code = int(code)
        if code == 0 or abs(code) > 6:
            raise DofMismatchError(f"UFF direction code {code} at node {node} is not one of +-1..6")
        return cls(int(node), abs(code) - 1, 1 if code > 0 else -1, group)

    @property
    def direction(self) -> str:
        """Signed direction such as ``"+X"`` or ``"-RZ"``."""
        return ("+" if self.sign > 0 else "-") + AXES[self.axis]

    @property
    def label(self) -> str:
        """``"node:dir"``, e.g. ``"101:+X"`` (group not shown)."""
        return f"{self.node}:{self.direction}"

    @property
    def full_label(self) -> str:
        """Label with the group, e.g. ``"hull/101:+X"``."""
        return f"{self.group}/{self.label}" if self.group else self.label

    @property
    def uff_code(self) -> int:
        """UFF direction code (+-1..6)."""
        return self.sign * (self.axis + 1)

    @property
    def is_rotation(self) -> bool:
        return self.axis >= 3

    @property
    def key(self) -> tuple:
        """(group, node, axis): the physical coordinate, sign ignored."""
        return (self.group, self.node, self.axis)

    def with_group(self, group: str) -> Dof:
        """The same DOF in another group (substructure).

        Parameters
        ----------
        group : str
            The new group ("" for none).
        """
        return replace(self, group=group)

    def __str__(self):
        return self.full_label


DofLike = Dof | str


class DofTable(Sequence):
    """An ordered, immutable table of distinct DOFs with fast lookup.

    Parameters
    ----------
    dofs : iterable of Dof or str
        The DOFs; labels are parsed. The same physical coordinate (node,
        axis, group) may appear once only.
    group : str, optional
        Group given to parsed labels that carry none.
    """

    def __init__(self, dofs: Iterable[DofLike] = (), group: str | None = None):
        if isinstance(dofs, DofTable) and group is None:
            self._dofs = dofs._dofs
            self._index = dofs._index
            return
        self._dofs = tuple(Dof.parse(d, group) for d in dofs)
        self._index = {}
        for i, d in enumerate(self._dofs):
            if d.key in self._index:
                j = self._index[d.key]
                raise DofMismatchError(f"DOF {d.full_label} appears twice in one table (positions {j} and {i})")
            self._index[d.key] = i

    # Sequence protocol
    def __len__(self):
        return len(self._dofs)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return DofTable(self._dofs[i])
        if isinstance(i, (list, np.ndarray)):
            return DofTable([self._dofs[k] for k in i])
        return self._dofs[i]

    def __eq__(self, other):
        other = other if isinstance(other, DofTable) else DofTable(other)
        return self._dofs == other._dofs

    def __hash__(self):
        return hash(self._dofs)

    def __repr__(self):
        shown = ", ".join(d.full_label for d in self._dofs[:6])
        more = f", ... ({len(self)} in all)" if len(self) > 6 else ""
        return f"DofTable([{shown}{more}])"

    @property
    def labels(self) -> list[str]:
        """Labels ``"node:dir"`` in order."""
        return [d.label for d in self._dofs]

    @property
    def full_labels(self) -> list[str]:
        return [d.full_label for d in self._dofs]

    @property
    def coords(self) -> np.ndarray:
        """(n, 3) positions in metres; NaN where a DOF has none."""
        out = np.full((len(self), 3), np.nan)
        for i, d in enumerate(self._dofs):
            if d.coord is not None:
                out[i] = d.coord
        return out

    def with_group(self, group: str) -> DofTable:
        """Every DOF moved to ``group``.

        Parameters
        ----------
        group : str
            The new group ("" for none).
        """
        return DofTable([d.with_group(group) for d in self._dofs])

    def _find(self, dof: Dof) -> int:
        i = self._index.get(dof.key)
        if i is not None:
            return i
        if not dof.group:  # a label without group matches any group if unique
            hits = [k for k, d in enumerate(self._dofs) if d.node == dof.node and d.axis == dof.axis]
            if len(hits) == 1:
                return hits[0]
            if len(hits) > 1:
                names = ", ".join(self._dofs[k].full_label for k in hits)
                raise DofMismatchError(f"DOF {dof.label} is ambiguous: it matches {names}; give the group")
        raise DofMismatchError(f"DOF {dof.full_label} is not in the table {self!r}")

    def locate(self, dofs: Iterable[DofLike]) -> tuple[np.ndarray, np.ndarray]:
        """Positions and signs of the requested DOFs.

        Parameters
        ----------
        dofs : iterable of Dof or labels
            The DOFs asked for; a missing one raises :class:`~hybridfbsm.errors.DofMismatchError`.

        Returns
        -------
        index : ndarray of int
            Position of each requested DOF in this table.
        sign : ndarray of float
            +1 where the stored and requested directions agree, -1 where they
            are opposite (multiply the data by it).
        """
        req = [Dof.parse(d) for d in dofs]
        idx = np.array([self._find(d) for d in req], dtype=int)
        sign = np.array([d.sign * self._dofs[i].sign for d, i in zip(req, idx, strict=True)], dtype=float)
        return idx, sign

    def pick(self, dofs: Iterable[DofLike]) -> tuple[np.ndarray, np.ndarray, DofTable]:
        """Like :meth:`locate`, plus the table of the picked DOFs as stored.

        The picked DOFs keep the stored group and coordinates (a bare label
        such as ``"101:+X"`` carries neither) and take the requested sign.

        Parameters
        ----------
        dofs : iterable of Dof or labels
            The DOFs asked for; a missing one raises :class:`~hybridfbsm.errors.DofMismatchError`.

        Returns
        -------
        index, sign : ndarray
            As :meth:`locate`.
        table : DofTable
            The stored DOFs at ``index`` with the requested signs (and the
            requested coordinates where a requested Dof has its own).
        """
        req = [Dof.parse(d) for d in dofs]
        idx, sign = self.locate(req)
        picked = [replace(self._dofs[i], sign=d.sign, coord=self._dofs[i].coord if d.coord is None else d.coord)
                  for d, i in zip(req, idx, strict=True)]
        return idx, sign, DofTable(picked)

    def contains(self, dof: DofLike) -> bool:
        """True when the table holds the physical coordinate of ``dof`` (any sign).

        Parameters
        ----------
        dof : Dof or label
        """
        try:
            self._find(Dof.parse(dof))
        except DofMismatchError:
            return False
        return True

    def match_coordinates(self, points: np.ndarray, tol: float) -> np.ndarray:
        """Indices of the nodes nearest to each point, within ``tol`` metres.

        Parameters
        ----------
        points : (n, 3) array
            Positions in metres.
        tol : float
            Largest accepted distance in metres.

        Returns
        -------
        ndarray of int, one table position per point (the first DOF of the
        nearest node).
        """
        xyz = self.coords
        ok = ~np.isnan(xyz).any(axis=1)
        if not ok.any():
            raise DofMismatchError("no DOF in the table has coordinates: cannot match by position")
        pts = np.atleast_2d(np.asarray(points, float))
        cand = np.flatnonzero(ok)
        dist = np.linalg.norm(xyz[cand][None, :, :] - pts[:, None, :], axis=2)
        best = dist.argmin(axis=1)
        for p, b in enumerate(best):
            if dist[p, b] > tol:
                raise DofMismatchError(
                    f"no node within {tol:g} m of point {tuple(np.round(pts[p], 6))}: nearest is "
                    f"{self._dofs[cand[b]].full_label} at {dist[p, b]:.4g} m")
        return cand[best]


def dof_list(nodes: Iterable[int], directions: Iterable[str] | str, group: str = "") -> DofTable:
    """Table of every node with every direction, node-major.

    Parameters
    ----------
    nodes : iterable of int
        Node ids.
    directions : iterable of str, or str
        Directions such as ``"XZ"`` or ``["X", "RZ"]`` (positive sense).
    group : str
        Group (substructure) of every DOF.

    Examples
    --------
    >>> dof_list([1, 2], "XZ").labels
    ['1:+X', '1:+Z', '2:+X', '2:+Z']
    """
    if isinstance(directions, str):
        directions = re.findall(r"[+-]?R?[XYZ]", directions.upper())
    return DofTable([Dof.parse(f"{n}:{d}", group) for n in nodes for d in directions])
