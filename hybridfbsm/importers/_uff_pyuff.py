"""UFF datasets our own parser does not read, read through pyuff: 2414 and 82.

- **2414** (analysis data at nodes): FE results such as a harmonic
  (frequency-response) solution, one record per frequency, or static and
  modal results. :func:`read_analysis` returns every record;
  :func:`frequency_response` stacks the frequency-response records into an
  array (n_f, n_dof), frequency first.
- **82** (trace lines): the wireframe lines of a test geometry
  (:func:`read_traces`).

Records are found by hybridfbsm's own scanner (so record numbers are the
ones our other messages use); each record is then cut out and handed to
pyuff. Everything pyuff returns is checked against the record's own counts,
because pyuff reads by position and does not notice a missing value. Any
fault raises :class:`~hybridfbsm.errors.FormatError` with one line naming the
file, the record and what was expected. Values are returned as stored: no
dataset 164 unit factors are applied (``units`` says what the file declares).
"""
from __future__ import annotations

import contextlib
import io
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import FormatError

from ._uff_geometry import _parse_164
from ._uff_records import Record, _File, _scan

__all__ = ["AnalysisData", "TraceLine", "NodalResponse", "read_analysis", "read_traces", "frequency_response"]

ANALYSIS_TYPES = {0: "unknown", 1: "static", 2: "normal mode", 3: "complex eigenvalue first order",
                  4: "transient", 5: "frequency response", 6: "buckling", 7: "complex eigenvalue second order",
                  9: "static non-linear"}
RESULT_TYPES = {2: "stress", 3: "strain", 4: "element force", 5: "temperature", 8: "displacement",
                9: "reaction force", 11: "velocity", 12: "acceleration", 15: "hydro-static pressure",
                94: "unknown scalar", 95: "unknown 3DOF vector", 96: "unknown 6DOF vector", 301: "sound pressure"}
LOCATIONS = {1: "data at nodes", 2: "data on elements", 3: "data at nodes on elements", 5: "data at points"}
#: data characteristic -> component names (vectors map onto DOF directions)
COMPONENTS = {1: ("value",), 2: ("+X", "+Y", "+Z"), 3: ("+X", "+Y", "+Z", "+RX", "+RY", "+RZ")}
_HEADER_LINES = 13  # records 1-13 of dataset 2414, after the type line


@dataclass(frozen=True)
class AnalysisData:
    """One dataset 2414 record (data at nodes).

    Parameters
    ----------
    record : int
        Record number in the file (1-based, as in error messages).
    label : int
        Analysis dataset label.
    name : str
        Analysis dataset name.
    analysis_type : str
        E.g. ``"frequency response"``, ``"static"``, ``"normal mode"``.
    result_type : str
        E.g. ``"displacement"``, ``"acceleration"`` (or ``"type N"``).
    components : tuple of str
        Column names of ``values``: ``("+X", "+Y", "+Z")`` for a 3-DOF vector.
    nodes : ndarray of int, shape (n_nodes,)
        Node numbers of the rows of ``values``.
    values : ndarray, shape (n_nodes, n_components)
        complex128 for complex data, float64 for real, as stored (file units).
    frequency_hz : float or None
        The solution frequency (Hz) of a frequency-response record.
    units : str
        Dataset 164's unit system description, or ``"unknown"``.
    id_lines : tuple of str
        The five ID lines.
    """

    record: int
    label: int
    name: str
    analysis_type: str
    result_type: str
    components: tuple
    nodes: np.ndarray
    values: np.ndarray
    frequency_hz: float | None
    units: str
    id_lines: tuple


@dataclass(frozen=True)
class TraceLine:
    """One dataset 82 record: a wireframe line through test nodes.

    Parameters
    ----------
    record : int
        Record number in the file (1-based).
    number : int
        Trace line number.
    color : int
        Colour code as stored.
    label : str
        Identification line.
    nodes : tuple of int
        The stored node sequence; 0 means "lift the pen" (move, don't draw).
    """

    record: int
    number: int
    color: int
    label: str
    nodes: tuple

    def segments(self) -> list[tuple[int, int]]:
        """The drawn node pairs (a, b), in order; pen-up zeros break the line."""
        pairs = []
        for a, b in zip(self.nodes, self.nodes[1:], strict=False):
            if a != 0 and b != 0 and a != b:
                pairs.append((a, b))
        return pairs


@dataclass(frozen=True)
class NodalResponse:
    """Frequency-response analysis records stacked along frequency.

    Parameters
    ----------
    freq_hz : ndarray, shape (n_f,)
        Solution frequencies (Hz), increasing.
    dofs : DofTable
        One DOF per node and vector component (``"node:+X"``).
    data : ndarray, complex128, shape (n_f, n_dof)
        Response values as stored (file units).
    result_type : str
        E.g. ``"displacement"``.
    units : str
        Dataset 164's unit system description, or ``"unknown"``.
    records : tuple of int
        The record numbers used, in frequency order.
    """

    freq_hz: np.ndarray
    dofs: DofTable
    data: np.ndarray
    result_type: str
    units: str
    records: tuple


# ====================================================================== pyuff
def _pyuff_set(f: _File, rec: Record) -> dict:
    """The record as pyuff's dictionary (the record alone, cut out of the file)."""
    import pyuff

    where = rec.where(f.path)
    body = f.buf[rec.start:rec.end]
    if not body.endswith(b"\n"):
        body += b"\n"
    text = b"    -1\n%6i\n" % rec.dataset + body + b"    -1\n"
    with tempfile.TemporaryDirectory() as tmp:
        one = Path(tmp) / "record.uff"
        one.write_bytes(text)
        try:
            # pyuff prints notes on unsupported layouts and may warn: both become our message
            with contextlib.redirect_stdout(io.StringIO()) as said, warnings.catch_warnings():
                warnings.simplefilter("ignore")
                dset = pyuff.UFF(str(one)).read_sets(0)
        except Exception as exc:  # pyuff raises bare Exception for every fault
            raise FormatError(f"{where}: pyuff cannot read this record ({exc})") from None
    note = said.getvalue().strip()
    if note:
        raise FormatError(f"{where}: pyuff cannot read this record ({' '.join(note.split())})")
    return dset


def _records(path, dataset: int, what: str, precheck=None) -> tuple[list[dict], list[Record], list[bytes], str]:
    """pyuff's dictionaries, our records and their raw bodies for one dataset type, and the file's units.

    ``precheck(where, body)`` runs on each record before pyuff sees it.
    """
    with _File(path) as f:
        recs = _scan(f)
        units = next((_parse_164(f, r).description or "unknown" for r in recs if r.dataset == 164), "unknown")
        mine = [r for r in recs if r.dataset == dataset]
        if not mine:
            sets = ", ".join(dict.fromkeys(f"{r.dataset}{'b' if r.binary else ''}" for r in recs))
            raise FormatError(f"{f.path}: holds no dataset {dataset} ({what}); it has datasets {sets}")
        bodies = [bytes(f.buf[r.start:r.end]) for r in mine]
        for r, body in zip(mine, bodies, strict=True):
            if precheck is not None:
                precheck(r.where(f.path), body)
        return [_pyuff_set(f, r) for r in mine], mine, bodies, units


def _int_list(values, where: str, what: str) -> list[int]:
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
        bad = next(float(v) for v in arr if not (np.isfinite(v) and v == round(v)))
        raise FormatError(f"{where}: {what} must be whole numbers, found {bad:g}")
    return [int(v) for v in arr]


# ======================================================================= 2414
def read_analysis(path) -> list[AnalysisData]:
    """Every dataset 2414 record (analysis data at nodes) of a UFF file.

    Parameters
    ----------
    path : path-like
        A UFF file with one or more 2414 records (other datasets are skipped).

    Returns
    -------
    list of AnalysisData
        In file order.

    Raises
    ------
    FormatError
        No 2414 record; data not at nodes (elements, points); a
        frequency-response record pyuff cannot read (other than single
        complex, or more than 3 components); value counts that do not match
        the record's own header; non-finite values.
    """
    sets, recs, bodies, units = _records(path, 2414, "analysis data", _check_2414_layout)
    return [_analysis(d, r, b, Path(path), units) for d, r, b in zip(sets, recs, bodies, strict=True)]


def _analysis(d: dict, rec: Record, body: bytes, path: Path, units: str) -> AnalysisData:
    where = rec.where(path)
    loc = d.get("dataset_location")
    if loc != 1:
        raise FormatError(f"{where}: holds {LOCATIONS.get(loc, f'location {loc}')}; hybridfbsm reads 2414 data "
                          "at nodes (dataset location 1) only")
    char, n_comp, dtype = d["data_characteristic"], d["number_of_data_values_for_the_data_component"], d["data_type"]
    names = COMPONENTS.get(char, tuple(f"c{k + 1}" for k in range(n_comp)))
    if len(names) != n_comp:
        raise FormatError(f"{where}: data characteristic {char} means {len(names)} values per node, but the "
                          f"header says {n_comp}")
    if dtype not in (2, 4, 5, 6):
        raise FormatError(f"{where}: data type {dtype} is not one of 2, 4 (real) or 5, 6 (complex)")
    if d["analysis_type"] == 5:
        nodes, values = _frequency_values(d, where, n_comp, dtype, body)
        freq = float(d["frequency"])
    else:
        nodes, values = _nodal_values(d, where, n_comp, dtype)
        freq = None
    if not np.all(np.isfinite(values)):
        raise FormatError(f"{where}: holds non-finite values (NaN or inf)")
    return AnalysisData(rec.number, int(d["analysis_dataset_label"]), d["analysis_dataset_name"].strip(),
                        ANALYSIS_TYPES.get(d["analysis_type"], f"type {d['analysis_type']}"),
                        RESULT_TYPES.get(d["result_type"], f"type {d['result_type']}"), names, nodes, values, freq,
                        units, tuple(d[f"id{k}"].strip() for k in range(1, 6)))


def _frequency_values(d: dict, where: str, n_comp: int, dtype: int,
                      body: bytes) -> tuple[np.ndarray, np.ndarray]:
    if dtype != 5 or n_comp > 3:
        raise FormatError(f"{where}: a frequency-response record is read (by pyuff) only as single-precision "
                          f"complex data (type 5) with up to 3 values per node; this one has data type {dtype} "
                          f"and {n_comp} values per node")
    nodes = _node_tokens(body, n_comp, where)
    cols = [np.asarray(d[k]) for k in ("x", "y", "z")[:n_comp]]
    if list(d.get("node_nums", [])) != nodes or any(len(c) != len(nodes) for c in cols):
        raise FormatError(f"{where}: pyuff's reading of the node values does not match the record layout")
    return np.array(nodes, dtype=int), np.column_stack(cols).astype(np.complex128)


def _node_tokens(body: bytes, n_comp: int, where: str) -> list[int]:
    """Node numbers of a frequency-response record, after checking its count of numbers."""
    tokens = b" ".join(body.split(b"\n")[_HEADER_LINES:]).split()
    step = 2 * n_comp + 1
    if len(tokens) % step:
        raise FormatError(f"{where}: {len(tokens)} numbers after the header are not a whole number of nodes "
                          f"(each node: its number and {n_comp} complex values, {step} numbers): a value is missing "
                          "or extra")
    return _int_list([float(t) for t in tokens[::step]], where, f"node numbers (every {step}th number)")


def _check_2414_layout(where: str, body: bytes) -> None:
    """pyuff reads frequency-response values by position: check the layout on the record itself first."""
    lines = body.split(b"\n")
    if len(lines) <= _HEADER_LINES:
        raise FormatError(f"{where}: too short; expected {_HEADER_LINES} header lines before the data")
    try:
        _, analysis, _, _, dtype, n_comp = (int(lines[8][k:k + 10]) for k in range(0, 60, 10))
    except ValueError:
        raise FormatError(f"{where}: record 9 (model, analysis, characteristic, result, data type, values per "
                          f"node) cannot be read: {lines[8][:60].decode('latin-1')!r}") from None
    if analysis == 5 and dtype == 5 and n_comp <= 3:
        _node_tokens(body, n_comp, where)


def _nodal_values(d: dict, where: str, n_comp: int, dtype: int) -> tuple[np.ndarray, np.ndarray]:
    per_node = n_comp * (2 if dtype in (5, 6) else 1)
    rows = d.get("data_at_node", [])
    nodes = d.get("node_nums", np.zeros(0, int))
    if len(rows) != len(nodes):
        raise FormatError(f"{where}: {len(nodes)} node lines but {len(rows)} value lines: expected one value line "
                          "per node")
    for k, row in enumerate(rows):
        if len(row) != per_node:
            raise FormatError(f"{where}: node {nodes[k]} has {len(row)} values, expected {per_node} "
                              f"({n_comp} {'complex' if per_node > n_comp else 'real'} values on one line)")
    if not rows:
        return np.zeros(0, int), np.zeros((0, n_comp))
    arr = np.vstack(rows)
    values = arr[:, 0::2] + 1j * arr[:, 1::2] if dtype in (5, 6) else arr.astype(np.float64)
    return np.asarray(nodes, dtype=int), values


def frequency_response(path) -> NodalResponse:
    """The frequency-response 2414 records of a file, stacked along frequency.

    Parameters
    ----------
    path : path-like
        A UFF file with one 2414 record (analysis type 5) per frequency, all
        at the same nodes with the same components and result type.

    Returns
    -------
    NodalResponse
        ``data`` (n_f, n_dof) complex, frequencies increasing.

    Raises
    ------
    FormatError
        No frequency-response record; records that differ in nodes,
        components or result type; two records at the same frequency.
    """
    recs = [a for a in read_analysis(path) if a.analysis_type == "frequency response"]
    if not recs:
        raise FormatError(f"{path}: has dataset 2414 records but none of analysis type 5 (frequency response)")
    recs.sort(key=lambda a: a.frequency_hz)
    first = recs[0]
    for a in recs[1:]:
        where = f"{path}: record {a.record} (dataset 2414)"
        if not np.array_equal(a.nodes, first.nodes) or a.components != first.components:
            raise FormatError(f"{where}: nodes or components differ from record {first.record}; every "
                              "frequency-response record must hold the same nodes and components")
        if a.result_type != first.result_type:
            raise FormatError(f"{where}: result type {a.result_type!r} differs from {first.result_type!r} in "
                              f"record {first.record}")
    freq = np.array([a.frequency_hz for a in recs])
    dup = np.flatnonzero(np.diff(freq) == 0)
    if dup.size:
        k = dup[0]
        raise FormatError(f"{path}: records {recs[k].record} and {recs[k + 1].record} (dataset 2414) are both at "
                          f"{freq[k]} Hz")
    if first.components == ("value",):
        raise FormatError(f"{path}: record {first.record} (dataset 2414) holds scalars, not DOF values; read it "
                          "with read_analysis")
    dofs = DofTable(Dof.parse(f"{n}:{c}") for n in first.nodes for c in first.components)
    data = np.stack([a.values.reshape(-1) for a in recs]).astype(np.complex128)
    return NodalResponse(freq, dofs, data, first.result_type, first.units, tuple(a.record for a in recs))


# ========================================================================= 82
def read_traces(path) -> list[TraceLine]:
    """Every dataset 82 record (trace lines of a test geometry) of a UFF file.

    Parameters
    ----------
    path : path-like
        A UFF file with one or more 82 records (other datasets are skipped).

    Returns
    -------
    list of TraceLine
        In file order; node 0 in ``nodes`` is a pen-up (see
        :meth:`TraceLine.segments`).

    Raises
    ------
    FormatError
        No 82 record; fewer nodes than the record's count, non-zero entries
        after it, or node numbers that are not whole non-negative numbers.
    """
    sets, recs, _, _ = _records(path, 82, "trace lines")
    return [_trace(d, r, Path(path)) for d, r in zip(sets, recs, strict=True)]


def _trace(d: dict, rec: Record, path: Path) -> TraceLine:
    where = rec.where(path)
    n = int(d["n_nodes"])
    nodes = _int_list(d["nodes"], where, "node numbers")
    if len(nodes) < n:
        raise FormatError(f"{where}: trace line {d['trace_num']} promises {n} nodes but {len(nodes)} follow")
    extra = [v for v in nodes[n:] if v != 0]
    if extra:
        raise FormatError(f"{where}: trace line {d['trace_num']} promises {n} nodes but more follow "
                          f"(node {extra[0]} after them); only zero padding may follow")
    if any(v < 0 for v in nodes[:n]):
        raise FormatError(f"{where}: trace line {d['trace_num']} has a negative node number "
                          f"{min(nodes[:n])}; expected node numbers > 0 or 0 for a pen-up")
    return TraceLine(rec.number, int(d["trace_num"]), int(d["color"]), d["id"].strip(), tuple(nodes[:n]))
