"""The assembly: substructures joined by connectors, coupled on request."""
from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..dofs import Dof
from ..errors import ConfigError, DofMismatchError, GridError, IllConditionedWarning
from ..frf import FRF, check_grid, check_kind
from ..interface import dofs_at
from ._blocks import _add_block, _full, _labels, _part, _table, _Target
from .connector import Connector, _solvable
from .kernels import (
    SingularInterfaceError,
    _chunks,
    condition_messages,
    interface_condition,
    interface_system,
    solve_interface,
    weak_connector_rows,
)
from .results import CoupledResult
from .sources import Substructure, _match_lines, _MatrixSource
from .sweep import _Sweeps


@dataclass
class _Plan:
    """Everything about one coupling job that does not depend on the lines."""

    freq: np.ndarray
    lines: dict            # sub name -> index array into its grid, or None
    outputs: list          # global Dofs
    inputs: list
    rows: dict             # sub name -> (out positions, row DOFs, n_out_s)
    cols: dict             # sub name -> (in positions, col DOFs, n_c_s)
    entries: dict          # sub name -> list of (rows (r,), c-index (r,), signs (r,))
    m: int
    row_names: list        # connector name of each row
    z: np.ndarray | None
    Z: np.ndarray | None
    rigid: np.ndarray


class Assembly(_Sweeps):
    """Substructures joined by connectors.

    Parameters
    ----------
    substructures : list of Substructure
        Distinct names.
    connectors : list of Connector
        Rows reference global DOFs ``"name/node:dir"`` of the substructures.
    """

    def __init__(self, substructures: Sequence[Substructure], connectors: Sequence[Connector]):
        self.subs: dict[str, Substructure] = {}
        for s in substructures:
            if s.name in self.subs:
                raise ConfigError(f"two substructures are named {s.name!r}")
            self.subs[s.name] = s
        names = [c.name for c in connectors]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigError(f"connector names must be unique: {sorted(dup)}")
        self.connectors = [self._locate(c) for c in connectors]
        for c in self.connectors:
            for d in c.dofs_a + c.dofs_b:
                self._owner(d, f"connector {c.name!r}")

    # ------------------------------------------------------------ DOF lookup
    def _locate(self, c: Connector) -> Connector:
        if c.points is None:
            return c
        sa, pa, sb, pb, dirs, tol = c.points
        a = self.dofs_at(sa, pa, dirs, tol)
        b = self.dofs_at(sb, pb, dirs, tol)
        return replace(c, dofs_a=tuple(a), dofs_b=tuple(b), points=None)

    def dofs_at(self, sub: str, point, directions="XYZ", tol: float = 1e-3) -> list[Dof]:
        """Global DOFs of substructure ``sub`` at the node nearest to ``point`` (m, global frame).

        Parameters
        ----------
        sub : str
            Substructure name.
        point : (3,) sequence
            Position (m, global frame).
        directions : str or sequence of str
            Directions wanted, e.g. "XYZ".
        tol : float
            Largest distance (m) from ``point`` to the node.
        """
        s = self._sub(sub, "dofs_at")
        return dofs_at([s.outputs, s.inputs], point, directions, tol, s.frame, s.name)

    def _sub(self, name: str, why: str) -> Substructure:
        if name not in self.subs:
            raise DofMismatchError(f"{why}: no substructure named {name!r}; have {sorted(self.subs)}")
        return self.subs[name]

    def _owner(self, d: Dof, why: str) -> Dof:
        """The DOF with its substructure's name as group."""
        if d.group:
            s = self._sub(d.group, f"{why}: DOF {d.full_label}")
            if d.node not in s.nodes:
                raise DofMismatchError(f"{why}: substructure {s.name!r} has no DOF at node {d.node} "
                                       f"(asked for {d.full_label})")
            return d
        hits = [s.name for s in self.subs.values() if d.node in s.nodes]
        if len(hits) != 1:
            what = "is ambiguous: node found in " + ", ".join(hits) if hits else "matches no substructure"
            raise DofMismatchError(f"{why}: DOF {d.label} {what}; write it as 'name/{d.label}'")
        return d.with_group(hits[0])

    # ----------------------------------------------------------------- grid
    def _grid(self, freq, resample: bool) -> tuple[np.ndarray, dict]:
        grids = {n: s.freq for n, s in self.subs.items() if s.freq is not None}
        if freq is None:
            if not grids:
                raise GridError("no substructure carries a frequency grid: give freq (Hz)")
            first_name, first = next(iter(grids.items()))
            same = all(len(g) == len(first) and np.allclose(g, first, rtol=1e-9, atol=1e-12) for g in grids.values())
            if same:
                freq = first
            elif not resample:
                desc = "; ".join(f"{n}: {len(g)} lines {g[0]:g}-{g[-1]:g} Hz" for n, g in grids.items())
                raise GridError(f"substructure frequency grids differ ({desc}); give freq= on a common grid or "
                                "pass resample=True")
            else:
                lo = max(g[0] for g in grids.values())
                hi = min(g[-1] for g in grids.values())
                if lo > hi:
                    raise GridError(f"substructure frequency grids do not overlap (common band {lo:g}-{hi:g} Hz "
                                    "is empty)")
                freq = first[(first >= lo - 1e-9) & (first <= hi + 1e-9)]
        freq = check_grid(np.asarray(freq, float), where="coupling grid")
        lines = {}
        for n, g in grids.items():
            idx = _match_lines(g, freq)
            if idx is None:
                if not resample:
                    raise GridError(f"substructure {n!r}: its {len(g)} lines {g[0]:g}-{g[-1]:g} Hz do not include "
                                    f"every line of the coupling grid ({len(freq)} lines {freq[0]:g}-{freq[-1]:g} "
                                    "Hz); pass resample=True to interpolate")
                if freq[0] < g[0] - 1e-9 or freq[-1] > g[-1] + 1e-9:
                    raise GridError(f"substructure {n!r}: grid {g[0]:g}-{g[-1]:g} Hz does not overlap the coupling "
                                    f"grid {freq[0]:g}-{freq[-1]:g} Hz")
            lines[n] = idx
        return freq, lines

    # ----------------------------------------------------------------- plan
    def _plan(self, outputs, inputs, freq, resample, overrides=None) -> _Plan:
        freq, lines = self._grid(freq, resample)
        outs = [self._owner(Dof.parse(d), "output") for d in _labels(outputs)]
        ins = [self._owner(Dof.parse(d), "input") for d in _labels(inputs)]
        if not outs or not ins:
            raise ConfigError("couple: give at least one output and one input DOF")
        # interface DOFs per substructure, (node, axis) -> index
        cidx = {n: {} for n in self.subs}
        cdofs = {n: [] for n in self.subs}
        why = {n: [] for n in self.subs}
        # entries[group][(side, j)]: the j-th term of each row on that side, so that no list repeats a row
        entries = {n: {} for n in self.subs}
        row_names = []
        r = 0
        for con in self.connectors:
            for ta, tb in zip(con.terms("a"), con.terms("b"), strict=True):
                for side, terms, sgn in (("a", ta, 1.0), ("b", tb, -1.0)):
                    for j, (d, wt) in enumerate(terms):
                        key = (d.node, d.axis)
                        table = cidx[d.group]
                        if key not in table:
                            table[key] = len(cdofs[d.group])
                            cdofs[d.group].append(Dof(d.node, d.axis, 1, d.group))
                            why[d.group].append(f"interface DOF of connector {con.name!r}")
                        entries[d.group].setdefault((side, j), []).append((r, table[key], sgn * wt * d.sign))
                row_names.append(con.name)
                r += 1
        m = r
        plan_rows, plan_cols, plan_entries = {}, {}, {}
        for n, s in self.subs.items():
            o_pos = [k for k, d in enumerate(outs) if d.group == n]
            i_pos = [k for k, d in enumerate(ins) if d.group == n]
            rows_d = [outs[k] for k in o_pos] + cdofs[n]
            cols_d = cdofs[n] + [ins[k] for k in i_pos]
            s.check([outs[k] for k in o_pos] + cdofs[n], "outputs",
                    ["requested output"] * len(o_pos) + why[n])
            s.check(cdofs[n] + [ins[k] for k in i_pos], "inputs", why[n] + ["requested input"] * len(i_pos))
            plan_rows[n] = (np.asarray(o_pos, int), rows_d, len(o_pos))
            plan_cols[n] = (np.asarray(i_pos, int), cols_d, len(cdofs[n]))
            plan_entries[n] = [tuple(np.asarray(v) for v in zip(*e, strict=True)) for e in entries[n].values() if e]
        z, Z, rigid = self._impedance(freq, resample, m, overrides)
        return _Plan(freq, lines, outs, ins, plan_rows, plan_cols, plan_entries, m, row_names, z, Z, rigid)

    def _impedance(self, freq, resample, m, overrides=None):
        """Stack connector impedances: diagonal z (n_f, m) or full Z (n_f, m, m), rigid mask (m,)."""
        overrides = overrides or {}
        blocks, rigid = [], []
        for con in self.connectors:
            if con.name in overrides:
                zc, rig = overrides[con.name]
            else:
                zc, rig = con.impedance(freq, resample), con.rigid_rows()
            rigid.append(rig)
            blocks.append(zc)
        rigid = np.concatenate(rigid)
        n_f = len(freq)
        if all(b.ndim == 2 for b in blocks):
            return np.concatenate(blocks, axis=1), None, rigid
        Z = np.zeros((n_f, m, m), complex)
        r = 0
        for b in blocks:
            k = b.shape[1]
            Z[:, r:r + k, r:r + k] = _full(b)
            r += k
        return None, Z, rigid

    def _blocks(self, plan: _Plan, sl: slice):
        """Connector-space blocks Y_oi, P, G, Q on the lines ``sl`` of the plan."""
        freq = plan.freq[sl]
        n_f, n_o, n_i, m = len(freq), len(plan.outputs), len(plan.inputs), plan.m
        Y_oi = _Target((n_f, n_o, n_i))
        P = _Target((n_f, n_o, m))
        G = _Target((n_f, m, m))
        Q = _Target((n_f, m, n_i))
        for n, s in self.subs.items():
            o_pos, rows_d, no = plan.rows[n]
            i_pos, cols_d, nc = plan.cols[n]
            if not plan.entries[n] and (len(o_pos) == 0 or len(i_pos) == 0):
                continue
            lines = plan.lines.get(n)
            y = s.receptance(freq, None if lines is None else lines[sl], rows_d, cols_d)
            y_o = np.arange(no)
            y_i = nc + np.arange(len(i_pos))
            one_o, one_i = np.ones(no), np.ones(len(i_pos))
            if len(o_pos) and len(i_pos):
                _add_block(Y_oi, o_pos, i_pos, y, y_o, y_i, one_o, one_i)
            for r1, c1, s1 in plan.entries[n]:
                if len(o_pos):
                    _add_block(P, o_pos, r1, y, y_o, c1, one_o, s1)
                if len(i_pos):
                    _add_block(Q, r1, i_pos, y, no + c1, y_i, s1, one_i)
                for r2, c2, s2 in plan.entries[n]:
                    _add_block(G, r1, r2, y, no + c1, c2, s1, s2)
        return Y_oi.zeroed, P.zeroed, G.zeroed, Q.zeroed

    def _per_line_bytes(self, plan: _Plan) -> int:
        n_o, n_i, m = len(plan.outputs), len(plan.inputs), plan.m
        b = 2 * n_o * n_i + n_o * m + 4 * m * m + 3 * m * n_i
        for n in self.subs:
            b += 2 * len(plan.rows[n][1]) * len(plan.cols[n][1])
            src = self.subs[n]._source
            if isinstance(src, _MatrixSource):
                b += 2 * src.K.shape[0] ** 2
        return 16 * b

    # ------------------------------------------------------------- couple
    def couple(self, outputs, inputs, kind: str = "receptance", freq=None, *, resample: bool = False,
               memory_mb: float | None = 256.0, regularise: float | None = None, diagnostics: bool = True,
               cond_warn: float = 1e8, input_sets=()) -> CoupledResult:
        """Coupled FRFs at the requested DOFs.

        Parameters
        ----------
        outputs, inputs : DOF labels
            Global DOFs ``"name/node:dir"`` (the name may be left out when
            the node is unique); the result's rows and columns in this order.
        kind : {"receptance", "mobility", "accelerance"}
            Kind of the result (SI).
        freq : (n_f,) array, optional
            Coupling grid in Hz. Default: the common grid of the FRF
            substructures (they must agree unless ``resample``).
        resample : bool
            Allow linear interpolation of FRFs (and frequency-dependent
            connectors) onto the grid; otherwise a mismatch is an error.
        memory_mb : float or None
            Budget for one frequency chunk's temporaries (None: one chunk).
        regularise : float, optional
            Truncated-SVD cutoff relative to the largest singular value.
        diagnostics : bool
            Compute the interface condition number per line and warn.
        cond_warn : float
            Condition number above which a line is reported.
        input_sets : sequence of sequences of DOF labels, optional
            Further input sets on the same system and grid, coupled with
            ``inputs`` in this one call (one plan, one set of blocks, one
            interface matrix per line); each set is solved as its own
            right-hand side, so its values equal a coupling of that set alone
            to the last bit. Their FRFs (``outputs`` x set) are
            ``CoupledResult.sets``.

        Returns
        -------
        CoupledResult
        """
        check_kind(kind)
        sets = [_labels(inputs)] + [_labels(x) for x in input_sets]
        union = list(dict.fromkeys(Dof.parse(d) for x in sets for d in x)) if input_sets else inputs
        plan = self._plan(outputs, union, freq, resample)
        pos = {d: k for k, d in enumerate(Dof.parse(d) for d in _labels(union))}
        cols = [slice(None)] if not input_sets else [np.array([pos[Dof.parse(d)] for d in x], int) for x in sets]
        n_f = len(plan.freq)
        data = np.empty((n_f, len(plan.outputs), len(plan.inputs)), complex)
        datas = [data] if not input_sets else [np.empty((n_f, len(plan.outputs), len(c)), complex) for c in cols]
        cond = np.empty(n_f) if diagnostics else None
        weak = {}
        singular = []
        for sl in _chunks(n_f, self._per_line_bytes(plan), memory_mb):
            Y_oi, P, G, Q = self._blocks(plan, sl)
            A, rhs = interface_system(G, Q, _part(plan.z, sl), _part(plan.Z, sl), plan.rigid)
            try:
                for c, out in zip(cols, datas, strict=True):
                    out[sl] = Y_oi[:, :, c] - P @ solve_interface(A, rhs[:, :, c], regularise)
            except np.linalg.LinAlgError:
                singular += [sl.start + j for j in range(A.shape[0]) if not _solvable(A[j])]
                for out in datas:
                    out[sl] = np.nan
                diagnostics = True
                if cond is None:
                    cond = np.full(n_f, np.nan)
            if diagnostics:
                cond[sl] = interface_condition(A)
                bad = np.flatnonzero(cond[sl] > cond_warn)
                if len(bad):
                    shares = weak_connector_rows(A[bad])
                    for b, sh in zip(bad, shares, strict=True):
                        weak[sl.start + b] = sh
        messages = condition_messages(plan.freq, cond, weak, plan.row_names, cond_warn) if diagnostics else []
        for msg in messages:
            warnings.warn(msg, IllConditionedWarning, stacklevel=2)
        if singular:
            shown = ", ".join(f"{plan.freq[j]:g}" for j in singular[:8]) + (" ..." if len(singular) > 8 else "")
            raise SingularInterfaceError(f"the interface matrix is singular at {len(singular)} line(s): {shown} Hz "
                                         "(see the IllConditionedWarning for the connectors); remove redundant "
                                         "connectors or pass regularise=1e-8")
        frfs = [FRF(plan.freq, d, _table(plan.outputs), _table(plan.inputs if isinstance(c, slice)
                                                             else [plan.inputs[k] for k in c]), "receptance",
                    source="coupled: " + " + ".join(self.subs)).to_kind(kind) for c, d in zip(cols, datas, strict=True)]
        return CoupledResult(frfs[0], cond, messages, plan.row_names, tuple(frfs[1:]))


# ---------------------------------------------------------------- decoupling
def decouple(assembly: Substructure, removed: Substructure, interface, outputs, inputs, kind: str = "receptance",
             freq=None, *, resample: bool = False, regularise: float | None = None,
             diagnostics: bool = True, memory_mb: float | None = 256.0) -> CoupledResult:
    """Remove a substructure from a measured or modelled assembly.

    The removed substructure enters with -Y and is joined rigidly to the
    assembly at ``interface`` (compatibility and equilibrium), which leaves
    the FRFs of what remains at the assembly's other DOFs.

    Parameters
    ----------
    assembly : Substructure
        The assembled system (its FRFs).
    removed : Substructure
        The part to take away.
    interface : sequence of labels or (assembly_label, removed_label) pairs
        DOFs of the removed part as present in both (labels without a
        substructure name are looked up in each). They must include every
        DOF through which the part was joined; for an elastic joint, the
        removed part's own side of it.
    outputs, inputs : labels of the assembly (the kept part's DOFs).
    kind, freq, resample, regularise, diagnostics, memory_mb : see :meth:`Assembly.couple`.
    """
    if assembly.name == removed.name:
        raise ConfigError("decouple: the assembly and the removed substructure need different names")
    a_dofs, r_dofs = [], []
    for item in _labels(interface):
        la, lr = (item, item) if not isinstance(item, (tuple, list)) else item
        da, dr = Dof.parse(la), Dof.parse(lr)
        a_dofs.append(da.with_group(assembly.name))
        r_dofs.append(dr.with_group(removed.name))
    con = Connector("decoupling interface", tuple(a_dofs), tuple(r_dofs), rigid=True)
    asm = Assembly([assembly, removed.negated()], [con])

    def own(labels):
        return [Dof.parse(d).with_group(assembly.name) if not Dof.parse(d).group else Dof.parse(d)
                for d in _labels(labels)]

    return asm.couple(own(outputs), own(inputs), kind, freq, resample=resample, memory_mb=memory_mb,
                      regularise=regularise, diagnostics=diagnostics)


def coupled_example() -> Assembly:
    """A two-mass assembly with a closed-form answer, for docs and tests.

    The "hull" is a 2 kg mass on a 1e4 N/m spring to ground (node 1, X); the
    "shaft" a free 1 kg mass (node 2, X); a 1e4 N/m "bearing" joins them.
    The coupled receptance is ``(K - w^2 M)^-1`` with ``M = diag(2, 1)`` and
    ``K = [[2e4, -1e4], [-1e4, 1e4]]``.

    Examples
    --------
    >>> import numpy as np
    >>> asm = coupled_example()
    >>> f = np.array([5.0, 20.0])
    >>> got = asm.couple(["hull/1:+X", "shaft/2:+X"], ["shaft/2:+X"], freq=f).data[:, :, 0]
    >>> w = 2 * np.pi * f[:, None, None]
    >>> Y = np.linalg.inv(np.array([[2e4, -1e4], [-1e4, 1e4]]) - w ** 2 * np.diag([2.0, 1.0]))
    >>> bool(np.allclose(got, Y[:, :, 1], rtol=1e-12))
    True
    """
    hull = Substructure.from_matrices("hull", [[2.0]], [[1e4]], [Dof(1, 0)])
    shaft = Substructure.from_matrices("shaft", [[1.0]], [[0.0]], [Dof(2, 0)])
    return Assembly([hull, shaft], [Connector("bearing", ["hull/1:+X"], ["shaft/2:+X"], stiffness=1e4)])
