"""HDF5 reader and writer: the versioned ``hybridfbsm.frf`` schema (version 1).

Layout (every name is documented in ``docs/formats.md``)::

    /                  attrs schema="hybridfbsm.frf", version=1, kind, units,
                             unit_label, source, created_by
    /freq_hz           float64 (n_f,), strictly increasing, attr units="Hz"
    /data              complex128 or complex64 (n_f, n_out, n_in), chunked along
                       frequency (about 1 MiB per chunk), attr units
    /outputs, /inputs  compound (n,): label, node, axis, sign, group, x, y, z
    /coherence         optional float64/float32 (n_f, n_out, n_in), same chunks

A frequency band is read by slicing ``data`` between the indices found in
``freq_hz``; a DOF subset by h5py fancy indexing on sorted indices; neither
loads the rest of the file.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import FormatError, GridError, KindError
from hybridfbsm.frf import FRF, SI_UNITS, check_grid, check_kind, uneven_spacing, unit_factor

from . import _io

SCHEMA = "hybridfbsm.frf"
VERSION = 1
_CHUNK_BYTES = 1 << 20
_DTYPES = {"complex128": np.complex128, "complex64": np.complex64}


def _h5py():
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - h5py is a dependency
        raise ImportError("reading or writing HDF5 needs h5py: pip install h5py") from exc
    return h5py


def _dof_dtype():
    h5py = _h5py()
    s = h5py.string_dtype("utf-8")
    return np.dtype([("label", s), ("node", "<i8"), ("axis", "i1"), ("sign", "i1"), ("group", s),
                     ("x", "<f8"), ("y", "<f8"), ("z", "<f8")])


def _dof_rows(table: DofTable) -> np.ndarray:
    rows = np.zeros(len(table), _dof_dtype())
    for k, d in enumerate(table):
        c = d.coord if d.coord is not None else (np.nan, np.nan, np.nan)
        rows[k] = (d.full_label, d.node, d.axis, d.sign, d.group, *c)
    return rows


def _dof_table(ds, where: str) -> DofTable:
    names = set(ds.dtype.names or ())
    need = {"node", "axis", "sign", "group", "x", "y", "z"}
    if not need <= names:
        raise FormatError(f"{where}: DOF table {ds.name} lacks the fields {sorted(need - names)}")
    rows = ds[()]
    out = []
    for k, r in enumerate(rows):
        group = r["group"].decode() if isinstance(r["group"], bytes) else str(r["group"])
        xyz = (float(r["x"]), float(r["y"]), float(r["z"]))
        coord = None if np.isnan(xyz).any() else xyz
        try:
            out.append(Dof(int(r["node"]), int(r["axis"]), int(r["sign"]), group, coord))
        except (ValueError, KeyError) as exc:
            raise FormatError(f"{where}: DOF table {ds.name} row {k}: {exc}") from None
    try:
        return DofTable(out)
    except (ValueError, KeyError) as exc:
        raise FormatError(f"{where}: DOF table {ds.name}: {exc}") from None


def _chunks(shape: tuple, itemsize: int, target: int = _CHUNK_BYTES) -> tuple:
    """Chunk shape: whole DOF planes, as many lines as fit in ``target`` bytes.

    When one line is larger than ``target`` the DOF axes are split too.
    """
    n_f, n_o, n_i = shape
    line = n_o * n_i * itemsize
    if line <= target:
        return (max(1, min(n_f, target // line)), n_o, n_i)
    n_i_c = max(1, min(n_i, target // (n_o * itemsize)))
    n_o_c = n_o if n_i_c > 1 or n_o * itemsize <= target else max(1, target // itemsize)
    return (1, n_o_c, n_i_c)


class Writer:
    """Write an FRF file block by block (for files larger than memory).

    Use as a context manager; the file appears under its name only when
    every line was written and the block closes without error.

    Parameters
    ----------
    path : path-like
    freq : (n_f,) array
        Frequencies in Hz, strictly increasing.
    outputs, inputs : DofTable or labels
    kind : str
    units : {"SI", "unknown"}
    dtype : {"complex128", "complex64"}
        Storage precision of ``data``.
    coherence : bool
        Create a ``coherence`` dataset (then every block must give one).
    source : str
        Stored as the ``source`` attribute.
    compression : str, optional
        h5py compression filter (e.g. "gzip"); none by default (speed).

    Examples
    --------
    Write a file block by block (frequency chunks) and read it back:

    >>> import os, tempfile
    >>> import numpy as np
    >>> from hybridfbsm import importers
    >>> from hybridfbsm.frf import frf_example
    >>> frf = frf_example()
    >>> path = os.path.join(tempfile.mkdtemp(), "chain.h5")
    >>> with Writer(path, frf.freq, frf.outputs, frf.inputs, frf.kind) as w:
    ...     for start in range(0, len(frf.freq), 50):
    ...         w.write(start, frf.data[start:start + 50])          # (n, n_out, n_in)
    >>> bool(np.array_equal(importers.read(path).data, frf.data))
    True
    """

    def __init__(self, path, freq, outputs, inputs, kind, units="SI", *, dtype="complex128",
                 coherence=False, source="", compression=None):
        self.path = path
        self.freq = check_grid(np.asarray(freq, float), where=str(path))
        self.outputs = outputs if isinstance(outputs, DofTable) else DofTable(outputs)
        self.inputs = inputs if isinstance(inputs, DofTable) else DofTable(inputs)
        self.kind = check_kind(kind)
        if units not in ("SI", "unknown"):
            raise KindError(f"HDF5 units must be 'SI' or 'unknown', got {units!r}")
        if dtype not in _DTYPES:
            raise ValueError(f"dtype must be one of {sorted(_DTYPES)}, got {dtype!r}")
        self.units, self.dtype, self.has_coh = units, dtype, coherence
        self.source, self.compression = source, compression
        self._done = np.zeros(len(self.freq), bool)

    @property
    def shape(self) -> tuple:
        return (len(self.freq), len(self.outputs), len(self.inputs))

    def __enter__(self):
        self._ctx = _io.atomic_path(self.path)
        tmp = self._ctx.__enter__()
        try:
            self._file = _h5py().File(tmp, "w")
            self._create()
        except BaseException as exc:
            self._ctx.__exit__(type(exc), exc, exc.__traceback__)
            raise
        return self

    def _create(self):
        from hybridfbsm import __version__

        f = self._file
        f.attrs.update(schema=SCHEMA, version=VERSION, kind=self.kind, units=self.units,
                       unit_label=SI_UNITS[self.kind] if self.units == "SI" else "unknown",
                       source=str(self.source), created_by=f"hybridfbsm {__version__}")
        fr = f.create_dataset("freq_hz", data=self.freq)
        fr.attrs["units"] = "Hz"
        item = np.dtype(self.dtype).itemsize
        chunks = _chunks(self.shape, item) if all(self.shape) else None
        d = f.create_dataset("data", shape=self.shape, dtype=self.dtype, chunks=chunks,
                             compression=self.compression)
        d.attrs["units"] = f.attrs["unit_label"]
        if self.has_coh:
            cdt = "float64" if self.dtype == "complex128" else "float32"
            f.create_dataset("coherence", shape=self.shape, dtype=cdt, chunks=_chunks(self.shape, item // 2),
                             compression=self.compression)
        for name, table in (("outputs", self.outputs), ("inputs", self.inputs)):
            t = f.create_dataset(name, data=_dof_rows(table))
            t.attrs.update(axes="X,Y,Z,RX,RY,RZ", coord_units="m")

    def write(self, start: int, block: np.ndarray, coherence: np.ndarray | None = None) -> None:
        """Store lines ``start .. start + len(block)`` (block shape (n, n_out, n_in))."""
        block = np.asarray(block)
        stop = start + block.shape[0]
        if block.shape[1:] != self.shape[1:] or start < 0 or stop > self.shape[0]:
            raise GridError(f"{self.path}: block of shape {block.shape} at line {start} does not fit {self.shape}")
        if self.has_coh and coherence is None:
            raise GridError(f"{self.path}: this file has a coherence dataset: give coherence= with every block")
        self._file["data"][start:stop] = block
        if self.has_coh:
            self._file["coherence"][start:stop] = coherence
        self._done[start:stop] = True

    def __exit__(self, et, ev, tb):
        self._file.close()
        if et is None and not self._done.all():
            k = int(np.flatnonzero(~self._done)[0])
            err = FormatError(f"{self.path}: only {int(self._done.sum())} of {len(self._done)} lines were "
                              f"written (line {k} is missing); the file is not kept")
            self._ctx.__exit__(FormatError, err, None)
            raise err
        self._ctx.__exit__(et, ev, tb)
        return False


def write(frf: FRF, path, *, dtype: str = "complex128", compression=None, block_lines: int = 4096) -> None:
    """Write an FRF as a ``hybridfbsm.frf`` version-1 HDF5 file (atomically).

    Parameters
    ----------
    frf : FRF
    path : path-like
    dtype : {"complex128", "complex64"}
        Storage precision; complex64 halves the size (single precision).
    compression : str, optional
        h5py filter, e.g. ``"gzip"``.
    block_lines : int
        Lines written per call (memory use stays near one block).
    """
    with Writer(path, frf.freq, frf.outputs, frf.inputs, frf.kind, frf.units, dtype=dtype,
                coherence=frf.coherence is not None, source=frf.source, compression=compression) as w:
        for s in range(0, len(frf.freq), block_lines):
            coh = None if frf.coherence is None else frf.coherence[s:s + block_lines]
            w.write(s, frf.data[s:s + block_lines], coh)


def _open(path):
    path = _io.check_file(path)
    h5py = _h5py()
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{path}: is not a readable HDF5 file ({exc})") from None
    try:
        _check_schema(f, path)
    except BaseException:
        f.close()
        raise
    return f


def _check_schema(f, path) -> None:
    schema = f.attrs.get("schema")
    schema = schema.decode() if isinstance(schema, bytes) else schema
    if schema != SCHEMA:
        got = "no root attribute 'schema'" if schema is None else f"schema={schema!r}"
        raise FormatError(f"{path}: is an HDF5 file of another schema ({got}); expected schema={SCHEMA!r} "
                          f"version {VERSION}")
    version = f.attrs.get("version")
    try:
        version = int(version)
    except (TypeError, ValueError):
        raise FormatError(f"{path}: schema {SCHEMA!r} without a valid integer 'version' attribute") from None
    if version != VERSION:
        newer = " (written by a newer hybridfbsm)" if version > VERSION else ""
        raise FormatError(f"{path}: schema {SCHEMA!r} version {version}{newer}; this reader knows version {VERSION}")
    for name in ("freq_hz", "data", "outputs", "inputs"):
        if name not in f:
            raise FormatError(f"{path}: schema {SCHEMA!r} file lacks the dataset /{name}")
    if f["data"].dtype.kind != "c" or f["data"].ndim != 3:
        raise FormatError(f"{path}: /data must be complex (n_f, n_out, n_in), got {f['data'].dtype} "
                          f"{f['data'].shape}")


def _attr(f, name, default=None):
    v = f.attrs.get(name, default)
    return v.decode() if isinstance(v, bytes) else v


def _meta(f, path) -> tuple[np.ndarray, DofTable, DofTable, str, str]:
    if f["freq_hz"].dtype.kind not in "fiu":
        raise FormatError(f"{path}: /freq_hz holds {f['freq_hz'].dtype} values; expected numbers (Hz)")
    freq = check_grid(f["freq_hz"][()], where=str(path))
    outs, ins = _dof_table(f["outputs"], str(path)), _dof_table(f["inputs"], str(path))
    shape = (len(freq), len(outs), len(ins))
    if f["data"].shape != shape:
        raise FormatError(f"{path}: /data has shape {f['data'].shape}, but freq_hz, outputs and inputs give {shape}")
    if "coherence" in f and f["coherence"].shape != shape:
        raise FormatError(f"{path}: /coherence has shape {f['coherence'].shape}, expected {shape}")
    return freq, outs, ins, _attr(f, "kind"), _attr(f, "units", "unknown")


def _subset(table: DofTable, req):
    """Sorted unique indices to read, order to restore, signs; None when all."""
    if req is None:
        return None
    req = [req] if isinstance(req, str) else list(req)
    idx, sign = table.locate(req)
    uniq, inv = np.unique(idx, return_inverse=True)
    dofs = DofTable([replace(table[i], sign=Dof.parse(r).sign) for i, r in zip(idx, req, strict=True)])
    return uniq, inv, sign, dofs


def _read_block(ds, lines: slice, so, si, dtype) -> np.ndarray:
    """Read a band and DOF subset of a 3-D dataset with at most one fancy index per read."""
    if so is None and si is None:
        out = np.empty((lines.stop - lines.start,) + ds.shape[1:], dtype)
        if out.size:
            ds.read_direct(out, np.s_[lines.start:lines.stop])
        return out
    io = so[0] if so is not None else np.arange(ds.shape[1])
    ii = si[0] if si is not None else np.arange(ds.shape[2])
    part = np.empty((lines.stop - lines.start, len(io), len(ii)), dtype)
    # whole chunks of lines at a time: the file's precision and the unused inputs are held for one block only
    c = ds.chunks[0] if ds.chunks else 1
    step = c * max(1, (16 * _CHUNK_BYTES) // (c * max(1, ds.shape[1] * ds.shape[2] * ds.dtype.itemsize)))
    for a in range(lines.start, lines.stop, step):
        b = min(a + step, lines.stop)
        block = ds[a:b, io, :] if so is not None else ds[a:b, :, :]
        part[a - lines.start:b - lines.start] = block[:, :, ii] if si is not None else block
    if so is not None and not np.array_equal(so[1], np.arange(len(so[1]))):
        part = part[:, so[1], :]
    if si is not None and not np.array_equal(si[1], np.arange(len(si[1]))):
        part = part[:, :, si[1]]
    return part


def _apply_signs(arr: np.ndarray, so, si) -> None:
    if so is not None and (so[2] < 0).any():
        arr *= so[2][None, :, None]
    if si is not None and (si[2] < 0).any():
        arr *= si[2][None, None, :]


def read(path, *, kind=None, units=None, band=None, outputs=None, inputs=None, allow_missing=False) -> FRF:
    """Read a ``hybridfbsm.frf`` HDF5 file, or a band / DOF subset of it.

    Parameters
    ----------
    path : path-like
    kind : str, optional
        Must agree with the file's kind when given.
    units : str, optional
        Unit of the values when the file says ``units="unknown"`` (e.g.
        ``"g/N"``); must be SI-compatible with a file in SI.
    band : (f_min_hz, f_max_hz), optional
        Read only these lines.
    outputs, inputs : DOF labels, optional
        Read only these DOFs (sign flips applied).
    allow_missing : bool
        Accept NaN values (missing pairs).

    Returns
    -------
    FRF
    """
    with _open(path) as f:
        freq, outs, ins, fkind, funits = _meta(f, path)
        kind_, factor, units_ = _declared(path, fkind, funits, kind, units)
        lines = _io.band_slice(freq, band, str(path))
        so, si = _subset(outs, outputs), _subset(ins, inputs)
        data = _read_block(f["data"], lines, so, si, np.complex128)
        _apply_signs(data, so, si)
        coh = None
        if "coherence" in f:
            coh = _read_block(f["coherence"], lines, so, si, np.float64)
    outs, ins = so[3] if so else outs, si[3] if si else ins
    _io.check_values(data, f"{path}: /data", allow_nan=allow_missing, freq=freq[lines], outputs=outs, inputs=ins)
    _io.check_scaled(data, factor, f"{path}: /data", freq[lines])
    _io.check_plausible(data, freq[lines], outs, ins, f"{path}: /data")
    coh = _io.check_coherence(coh, freq[lines], outs, ins, f"{path}: /coherence")
    if factor != 1.0:
        data *= factor
    return FRF(freq[lines], data, outs, ins, kind_, units_, coh, str(path))


def _declared(path, fkind, funits, kind, units) -> tuple[str, float, str]:
    """Kind, factor and units after checking the arguments against the file."""
    if funits not in ("SI", "unknown"):
        raise KindError(f"{path}: attribute 'units' is {funits!r}; expected 'SI' or 'unknown' (the file's own "
                        "unit goes in 'unit_label')")
    try:
        fkind = check_kind(fkind) if fkind else None
    except KindError as exc:
        raise KindError(f"{path}: attribute 'kind': {exc}") from None
    if kind is not None and fkind and check_kind(kind) != fkind:
        raise KindError(f"{path}: the file holds {fkind} FRFs but kind={kind!r} was given; convert with FRF.to_kind")
    kind = fkind or kind
    if kind is None:
        raise KindError(f"{path}: the file has no 'kind' attribute; pass kind=")
    if units is None or str(units).lower() == "unknown":
        return kind, 1.0, funits if units is None else "unknown"
    factor = 1.0 if str(units).upper() == "SI" else unit_factor(units, kind)
    if funits == "SI":
        if abs(factor - 1.0) > 1e-12:
            raise KindError(f"{path}: inconsistent units: the file is in SI but units={units!r} was given")
        return kind, 1.0, "SI"
    return kind, factor, "SI"


def tables(path) -> tuple[np.ndarray, DofTable, DofTable]:
    """The file's lines (Hz) and output and input DOF tables, checked as ``read`` checks them; ``data`` is not read."""
    with _open(path) as f:
        return _meta(f, path)[:3]


def summary(path) -> dict:
    """Attributes, shapes and DOF labels of an HDF5 FRF file; ``data`` is not read."""
    with _open(path) as f:
        freq, outs, ins, kind, units = _meta(f, path)
        d = f["data"]
        problem = None
        try:  # the attribute checks of read(); no kind at all is not a file problem (read takes kind=)
            _declared(path, kind, units, None if kind else "receptance", None)
        except KindError as exc:
            problem = str(exc)
        return {"format": "hdf5", "schema": SCHEMA, "version": VERSION, "n_freq": len(freq),
                "f_min_hz": float(freq[0]), "f_max_hz": float(freq[-1]), "kind": kind, "units": units,
                "outputs": outs.labels, "inputs": ins.labels, "n_functions": len(outs) * len(ins),
                "dtype": str(d.dtype), "chunks": list(d.chunks) if d.chunks else None,
                "coherence": "coherence" in f, "source": _attr(f, "source", ""),
                "unit_label": _attr(f, "unit_label", None), "uneven_lines": uneven_spacing(freq), "problem": problem}
