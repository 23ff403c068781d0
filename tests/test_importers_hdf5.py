"""HDF5 schema hybridfbsm.frf v1: round trips, band/DOF reads, schema checks, streaming writer."""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from hybridfbsm import FRF, Dof, importers
from hybridfbsm.errors import FormatError, GridError, KindError
from hybridfbsm.importers import hdf5


def make_frf(n_f=300, n_o=4, n_i=3, coherence=False, seed=2):
    rng = np.random.default_rng(seed)
    shape = (n_f, n_o, n_i)
    data = rng.normal(size=shape) + 1j * rng.normal(size=shape)
    outs = [Dof(k + 1, k % 3, -1 if k == 1 else 1, "shaft", coord=(0.1 * k, 0.0, 0.0)) for k in range(n_o)]
    ins = [f"{10 + k}:+Z" for k in range(n_i)]
    coh = rng.uniform(size=shape) if coherence else None
    return FRF(np.linspace(0, 500, n_f), data, outs, ins, "receptance", coherence=coh)


def test_round_trip_exact_with_coords_groups_signs(tmp_path):
    frf = make_frf(coherence=True)
    p = tmp_path / "a.h5"
    importers.write(frf, p)
    back = importers.read(p)
    np.testing.assert_array_equal(back.data, frf.data)
    np.testing.assert_array_equal(back.freq, frf.freq)
    np.testing.assert_array_equal(back.coherence, frf.coherence)
    assert back.outputs == frf.outputs and back.outputs[1].sign == -1
    assert back.outputs[3].coord == pytest.approx((0.3, 0.0, 0.0)) and back.outputs[0].group == "shaft"
    assert back.kind == "receptance" and back.units == "SI"


def test_schema_layout_and_chunking(tmp_path):
    frf = make_frf(n_f=20000, n_o=8, n_i=8)
    p = tmp_path / "s.hdf5"
    hdf5.write(frf, p)
    with h5py.File(p, "r") as f:
        assert f.attrs["schema"] == "hybridfbsm.frf" and f.attrs["version"] == 1
        assert f.attrs["kind"] == "receptance" and f.attrs["unit_label"] == "m/N"
        d = f["data"]
        assert d.dtype == np.complex128 and d.shape == (20000, 8, 8)
        assert d.chunks[1:] == (8, 8) and 1 < d.chunks[0] < 20000  # whole DOF planes, a block of lines
        assert d.chunks[0] * 8 * 8 * 16 <= 1 << 20
        assert set(f["outputs"].dtype.names) >= {"label", "node", "axis", "sign", "group", "x", "y", "z"}
        assert f["freq_hz"].attrs["units"] == "Hz"
    s = importers.summary(p)
    assert (s["n_freq"], s["f_min_hz"], s["f_max_hz"], s["kind"]) == (20000, 0.0, 500.0, "receptance")
    assert s["outputs"][1] == "2:-Y" and s["format"] == "hdf5"


def test_complex64_storage(tmp_path):
    frf = make_frf()
    p = tmp_path / "c.h5"
    hdf5.write(frf, p, dtype="complex64")
    back = hdf5.read(p)
    np.testing.assert_array_equal(back.data, frf.data.astype(np.complex64))
    assert importers.summary(p)["dtype"] == "complex64"


def test_band_and_dof_subset(tmp_path):
    frf = make_frf()
    p = tmp_path / "b.h5"
    hdf5.write(frf, p)
    part = hdf5.read(p, band=(100, 200), outputs=["4:+X", "2:+Y"], inputs=["12:-Z", "10:+Z"])
    ref = frf.band(100, 200).sel(outputs=["4:+X", "2:+Y"], inputs=["12:-Z", "10:+Z"])
    np.testing.assert_array_equal(part.freq, ref.freq)
    np.testing.assert_array_equal(part.data, ref.data)
    assert part.outputs.labels == ["4:+X", "2:+Y"] and part.outputs[0].coord == pytest.approx((0.3, 0, 0))
    only_in = hdf5.read(p, inputs=["11:+Z"])
    np.testing.assert_array_equal(only_in.data, frf.data[:, :, 1:2])


def test_another_schema_or_version(tmp_path):
    p = tmp_path / "o.h5"
    with h5py.File(p, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(FormatError, match="another schema \\(no root attribute 'schema'\\)"):
        importers.read(p)
    with h5py.File(p, "w") as f:
        f.attrs["schema"] = "someone.else"
    with pytest.raises(FormatError, match="schema='someone.else'"):
        hdf5.read(p)
    good = tmp_path / "g.h5"
    hdf5.write(make_frf(), good)
    with h5py.File(good, "a") as f:
        f.attrs["version"] = 2
    with pytest.raises(FormatError, match="version 2 \\(written by a newer hybridfbsm\\)"):
        hdf5.read(good)


def test_damaged_files(tmp_path):
    p = tmp_path / "d.h5"
    hdf5.write(make_frf(), p)
    with h5py.File(p, "a") as f:
        del f["inputs"]
    with pytest.raises(FormatError, match="lacks the dataset /inputs"):
        hdf5.read(p)
    q = tmp_path / "fake.h5"
    q.write_bytes(b"not hdf5 at all")
    with pytest.raises(FormatError, match="not a readable HDF5"):
        importers.read(q)
    r = tmp_path / "shape.h5"
    hdf5.write(make_frf(), r)
    with h5py.File(r, "a") as f:
        f["freq_hz"][5] = 0.0
    with pytest.raises(GridError, match="not strictly increasing"):
        hdf5.read(r)


def test_kind_and_units_arguments(tmp_path):
    frf = make_frf().replace(units="unknown")
    p = tmp_path / "k.h5"
    hdf5.write(frf, p)
    assert hdf5.read(p).units == "unknown"
    mm = hdf5.read(p, units="mm/N")
    np.testing.assert_allclose(mm.data, 1e-3 * frf.data)
    with pytest.raises(KindError, match="kind='mobility'"):
        hdf5.read(p, kind="mobility")
    si = tmp_path / "si.h5"
    hdf5.write(make_frf(), si)
    with pytest.raises(KindError, match="inconsistent units"):
        hdf5.read(si, units="mm/N")


def test_nan_needs_allow_missing(tmp_path):
    frf = make_frf()
    data = frf.data.copy()
    data[:, 0, 0] = np.nan
    p = tmp_path / "n.h5"
    hdf5.write(frf.replace(data=data), p)
    with pytest.raises(FormatError, match="not finite"):
        hdf5.read(p)
    assert np.isnan(hdf5.read(p, allow_missing=True).data[:, 0, 0]).all()


def test_streaming_writer_incomplete_leaves_nothing(tmp_path):
    frf = make_frf()
    p = tmp_path / "w.h5"
    with pytest.raises(FormatError, match="only 100 of 300 lines"):
        with hdf5.Writer(p, frf.freq, frf.outputs, frf.inputs, frf.kind) as w:
            w.write(0, frf.data[:100])
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError):
        with hdf5.Writer(p, frf.freq, frf.outputs, frf.inputs, frf.kind) as w:
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with hdf5.Writer(p, frf.freq, frf.outputs, frf.inputs, frf.kind) as w:
        for s in range(0, 300, 64):
            w.write(s, frf.data[s:s + 64])
    np.testing.assert_array_equal(hdf5.read(p).data, frf.data)
