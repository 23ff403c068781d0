"""Small helpers of the assembly and the sweep: block accumulation into interface matrices, DOF lists."""
from __future__ import annotations

import numpy as np

from ..dofs import Dof, DofTable
from ..errors import DofMismatchError
from .sources import _as_slice


def _full(z: np.ndarray) -> np.ndarray:
    return z if z.ndim == 3 else np.einsum("fk,kl->fkl", z, np.eye(z.shape[1]))


def _part(x, sl):
    return None if x is None else x[sl]


def _index_pair(rows: np.ndarray, cols: np.ndarray):
    """Index for [:, rows, cols]: slices where the positions are contiguous ranges."""
    r, c = _as_slice(np.asarray(rows, int)), _as_slice(np.asarray(cols, int))
    if isinstance(r, slice) or isinstance(c, slice):
        return r, c
    return r[:, None], c[None, :]


class _Target:
    """An accumulator that is written, not added to, by a first block covering all of it."""

    def __init__(self, shape):
        self.array = np.empty(shape, complex)
        self.fresh = True

    def add(self, tr, tc, src, negate: bool):
        full = all(isinstance(x, slice) and x.start == 0 and x.stop == n
                   for x, n in ((tr, self.array.shape[1]), (tc, self.array.shape[2])))
        if self.fresh and full:
            if negate:
                np.negative(src, out=self.array)
            else:
                np.copyto(self.array, src)
            self.fresh = False
            return
        arr = self.zeroed
        if negate:
            arr[:, tr, tc] -= src
        else:
            arr[:, tr, tc] += src

    @property
    def zeroed(self):
        if self.fresh:
            self.array[...] = 0.0
            self.fresh = False
        return self.array


def _add_block(T: _Target, t_rows, t_cols, S: np.ndarray, s_rows, s_cols, w_rows, w_cols):
    """T[:, t_rows, t_cols] += outer(w_rows, w_cols) * S[:, s_rows, s_cols], with views where possible."""
    sr, sc = _index_pair(s_rows, s_cols)
    src = S[:, sr, sc]
    w = np.outer(w_rows, w_cols)
    negate = bool(np.all(w == -1))
    if not negate and not np.all(w == 1):
        src = src * w[None]
    tr, tc = _index_pair(t_rows, t_cols)
    T.add(tr, tc, src, negate)


def _labels(dofs) -> list:
    if isinstance(dofs, (str, Dof)):
        return [dofs]
    return list(dofs)


def _table(dofs: list[Dof]) -> DofTable:
    try:
        return DofTable(dofs)
    except DofMismatchError as exc:
        raise DofMismatchError(f"requested DOFs repeat a coordinate: {exc}") from None

