"""UFF reader and writer: dialects, units, DOFs, bad input, pyuff as the peer."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import pyuff

from hybridfbsm import FRF, Dof, importers
from hybridfbsm.errors import DofMismatchError, FormatError, GridError, HybridFBSMWarning, KindError
from hybridfbsm.importers import uff


# ----------------------------------------------------------------- helpers
def make_frf(n_f=64, outs=("1:+X", "2:-Y", "3:+Z"), ins=("1:+X", "5:+RZ"), kind="accelerance", seed=0,
             df=0.5, f0=0.0, coherence=False):
    rng = np.random.default_rng(seed)
    freq = f0 + df * np.arange(n_f)
    shape = (n_f, len(outs), len(ins))
    data = rng.normal(size=shape) + 1j * rng.normal(size=shape)
    coh = rng.uniform(size=shape) if coherence else None
    return FRF(freq, data, list(outs), list(ins), kind, coherence=coh)


def rec58(values, *, n_pts=None, ord_type=6, even=1, x_min=0.0, dx=1.0, func_type=4, rsp=(1, 1), ref=(2, 1),
          specs=((18, "Hz"), (12, "NONE"), (13, "NONE")), eol="\n", lines=None):
    """Text of one dataset 58 record; ``lines`` gives the data lines verbatim."""
    cplx = ord_type in (5, 6)
    n_pts = n_pts if n_pts is not None else (len(values) // (2 if cplx else 1) if even else
                                             len(values) // (3 if cplx else 2))
    head = ["    -1", "    58", "id1", "NONE", "NONE", "NONE", "NONE",
            f"{func_type:5d}{0:10d}{0:5d}{0:10d} {'NONE':<10}{rsp[0]:10d}{rsp[1]:4d} "
            f"{'NONE':<10}{ref[0]:10d}{ref[1]:4d}",
            f"{ord_type:10d}{n_pts:10d}{even:10d}{x_min:13.5e}{dx:13.5e}{0.0:13.5e}"]
    for spec, unit in specs:
        head.append(f"{spec:10d}{0:5d}{0:5d}{0:5d} {'NONE':<20} {unit:<20}")
    head.append(f"{0:10d}{0:5d}{0:5d}{0:5d} {'NONE':<20} {'NONE':<20}")
    if lines is None:
        per = 4 if ord_type in (4, 6) else 6
        fmt = "%20.12e" if ord_type in (4, 6) else "%13.5e"
        lines = ["".join(fmt % v for v in values[k:k + per]) for k in range(0, len(values), per)]
    return eol.join(head + list(lines) + ["    -1"]) + eol


def units164(length=1.0, force=1.0, desc="SI"):
    return (f"    -1\n   164\n{1:10d}{desc:<20}{2:10d}\n" +
            ("%25.16e%25.16e%25.16e\n%25.16e\n" % (length, force, 1.0, 273.15)).replace("e", "D") + "    -1\n")


def flat(y):
    return np.column_stack([y.real, y.imag]).ravel()


def write_text(path, text, encoding="latin-1"):
    path.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return path


# ------------------------------------------------------------- round trips
@pytest.mark.parametrize("binary", [False, True])
def test_double_round_trip_values_dofs_kind(tmp_path, binary):
    frf = make_frf()
    p = tmp_path / "a.uff"
    uff.write(frf, p, binary=binary)
    back = uff.read(p)
    assert back.kind == "accelerance" and back.units == "SI"
    assert back.outputs == frf.outputs and back.inputs == frf.inputs
    assert back.outputs[1].sign == -1
    np.testing.assert_array_equal(back.freq, frf.freq)
    tol = 0.0 if binary else 1e-12
    assert np.abs(back.data - frf.data).max() <= tol * np.abs(frf.data).max()


@pytest.mark.parametrize("binary", [False, True])
def test_single_precision_round_trip(tmp_path, binary):
    frf = make_frf()
    p = tmp_path / "s.uff"
    uff.write(frf, p, binary=binary, precision="single")
    back = uff.read(p)
    assert uff.summary(p)["precision"] == ["single"]
    assert np.abs(back.data - frf.data).max() <= 1e-5 * np.abs(frf.data).max()
    p2 = tmp_path / "s2.uff"
    uff.write(back, p2, binary=binary, precision="single")
    np.testing.assert_array_equal(uff.read(p2).data, back.data)  # single values survive exactly


def test_receptance_mobility_spec_types(tmp_path):
    for kind, spec in (("receptance", 8), ("mobility", 11), ("accelerance", 12)):
        p = tmp_path / f"{kind}.uff"
        uff.write(make_frf(kind=kind), p)
        assert uff.read_headers(p)[0].ordinate.spec == spec
        assert uff.read(p).kind == kind


def test_coherence_kept_beside_frf(tmp_path):
    frf = make_frf(coherence=True)
    p = tmp_path / "c.uff"
    uff.write(frf, p)
    types = [h.func_type for h in uff.read_headers(p)]
    assert types.count(6) == types.count(4) == 6
    back = uff.read(p)
    np.testing.assert_allclose(back.coherence, frf.coherence, rtol=1e-12)


def test_coordinates_from_2411_into_dof_table(tmp_path):
    frf = make_frf()
    outs = [Dof(d.node, d.axis, d.sign, coord=(0.1 * d.node, 0.0, -0.5)) for d in frf.outputs]
    frf = frf.replace(outputs=outs)
    p = tmp_path / "g.uff"
    uff.write(frf, p)
    back = uff.read(p)
    assert back.outputs[2].coord == pytest.approx((0.3, 0.0, -0.5))
    assert uff.summary(p)["n_nodes"] == 3


def test_band_and_dof_subset(tmp_path):
    frf = make_frf(n_f=200)
    for binary in (False, True):
        p = tmp_path / f"b{binary}.uff"
        uff.write(frf, p, binary=binary)
        part = uff.read(p, band=(10, 20), outputs=["2:+Y", "1:+X"], inputs=["5:-RZ"])
        ref = frf.band(10, 20).sel(outputs=["2:+Y", "1:+X"], inputs=["5:-RZ"])
        np.testing.assert_array_equal(part.freq, ref.freq)
        np.testing.assert_allclose(part.data, ref.data, rtol=1e-11, atol=0)
        assert part.outputs.labels == ["2:+Y", "1:+X"] and part.inputs.labels == ["5:-RZ"]


def test_uneven_abscissa_written_when_grid_is_not_even(tmp_path):
    frf = make_frf(n_f=5).replace(freq=np.array([1.0, 2.0, 4.0, 8.0, 16.0]))
    p = tmp_path / "u.uff"
    uff.write(frf, p)
    assert not uff.read_headers(p)[0].even
    back = uff.read(p)
    np.testing.assert_array_equal(back.freq, frf.freq)
    np.testing.assert_allclose(back.data, frf.data, rtol=1e-11)


def test_nothing_half_written_on_error(tmp_path):
    frf = make_frf()
    data = frf.data.copy()
    data[3, 0, 0] = np.nan
    p = tmp_path / "x.uff"
    p.write_text("old")
    with pytest.raises(FormatError, match="not finite at 1.5 Hz"):
        uff.write(frf.replace(data=data), p)
    assert p.read_text() == "old"
    assert [q.name for q in tmp_path.iterdir()] == ["x.uff"]


def test_missing_pair_not_written_and_read_back_refused(tmp_path):
    frf = make_frf()
    data = frf.data.copy()
    data[:, 2, 1] = np.nan
    p = tmp_path / "m.uff"
    uff.write(frf.replace(data=data), p)
    assert len(uff.read_headers(p)) == 5
    with pytest.raises(DofMismatchError, match=r"lacks 1 output/input pair\(s\): 3:\+Z / 5:\+RZ"):
        uff.read(p)
    back = uff.read(p, allow_missing=True)
    assert np.isnan(back.data[:, 2, 1]).all() and np.isfinite(back.data[:, :2]).all()


# ------------------------------------------------------------ pyuff as peer
def test_pyuff_reads_our_files(tmp_path):
    frf = make_frf()
    for binary in (False, True):
        p = tmp_path / f"ours{binary}.uff"
        uff.write(frf, p, binary=binary)
        sets = [s for s in pyuff.UFF(str(p)).read_sets() if s["type"] == 58]
        assert len(sets) == 6
        by_pair = {(s["rsp_node"], s["rsp_dir"], s["ref_node"], s["ref_dir"]): s for s in sets}
        s = by_pair[(2, -2, 5, 6)]
        assert s["func_type"] == 4 and s["ordinate_spec_data_type"] == 12 and s["orddenom_spec_data_type"] == 13
        np.testing.assert_allclose(s["data"], frf.data[:, 1, 1], rtol=1e-11)
        np.testing.assert_allclose(s["x"], frf.freq)
    units = [s for s in pyuff.UFF(str(tmp_path / "oursFalse.uff")).read_sets() if s["type"] == 164][0]
    assert units["length"] == 1.0 and units["force"] == 1.0


def _pyuff_frf(node, dirn, ref, rdir, data, x, binary=0, spacing=1, ord_type=6, units=("NONE", "NONE")):
    return {"type": 58, "binary": binary, "func_type": 4, "rsp_node": node, "rsp_dir": dirn, "ref_node": ref,
            "ref_dir": rdir, "data": data, "x": x, "abscissa_spacing": spacing, "ord_data_type": ord_type,
            "abscissa_spec_data_type": 18, "ordinate_spec_data_type": 12, "orddenom_spec_data_type": 13,
            "ordinate_axis_units_lab": units[0], "orddenom_axis_units_lab": units[1], "id1": "pyuff"}


@pytest.mark.parametrize("binary", [0, 1])
def test_files_written_by_pyuff(tmp_path, binary):
    x = np.arange(0, 100.0, 0.5)
    rng = np.random.default_rng(3)
    ys = [rng.normal(size=x.size) + 1j * rng.normal(size=x.size) for _ in range(4)]
    p = tmp_path / "pyuff.uff"
    pairs = [(7, 3, 1, 3), (8, -3, 1, 3), (7, 3, 2, -1), (8, -3, 2, -1)]
    pyuff.UFF(str(p)).write_sets([_pyuff_frf(*pr, y, x, binary) for pr, y in zip(pairs, ys, strict=True)], mode="add")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pyuff's 58b byte count for complex data
        back = importers.read(p)
    assert back.kind == "accelerance" and back.units == "unknown"
    assert back.outputs.labels == ["7:+Z", "8:-Z"] and back.inputs.labels == ["1:+Z", "2:-X"]
    np.testing.assert_array_equal(back.freq, x)
    for (i, j), y in zip([(0, 0), (1, 0), (0, 1), (1, 1)], ys, strict=True):
        np.testing.assert_allclose(back.data[:, i, j], y, rtol=1e-10)
    flipped = back.sel(outputs=["8:+Z"], inputs=["2:+X"])
    np.testing.assert_allclose(flipped.data[:, 0, 0], ys[3], rtol=1e-10)  # two sign flips


def test_pyuff_58b_complex_byte_count_dialect(tmp_path):
    x = np.arange(10.0)
    p = tmp_path / "b.uff"
    pyuff.UFF(str(p)).write_sets([_pyuff_frf(1, 1, 1, 1, x + 1j * x, x, binary=1)], mode="add")  # (pyuff's
    # binary writer truncates its own file in "overwrite" mode)
    with pytest.warns(HybridFBSMWarning, match="byte count"):
        back = uff.read(p)
    np.testing.assert_array_equal(back.data[:, 0, 0], x + 1j * x)


def test_pyuff_uneven_real_single_and_units(tmp_path):
    x = np.array([1.0, 2.0, 3.5, 7.0])
    p = tmp_path / "u.uff"
    sets = [dict(_pyuff_frf(1, 2, 1, 2, np.array([1.0, 2.0, 3.0, 4.0]) + 0j, x, spacing=0, ord_type=6,
                            units=("g", "N")))]
    pyuff.UFF(str(p)).write_sets(sets, mode="overwrite")
    back = uff.read(p)
    np.testing.assert_allclose(back.freq, x)
    assert back.units == "SI"
    np.testing.assert_allclose(back.data[:, 0, 0].real, 9.80665 * np.array([1.0, 2, 3, 4]))


# ---------------------------------------------------------------- dialects
def test_crlf_and_lf_read_the_same(tmp_path):
    y = np.arange(8) * 0.25 + 1j
    a = uff.read(write_text(tmp_path / "lf.uff", rec58(flat(y))))
    b = uff.read(write_text(tmp_path / "crlf.uff", rec58(flat(y), eol="\r\n")))
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.data[:, 0, 0], y)


def test_touching_fields_and_fortran_d_exponents_in_data(tmp_path):
    lines = [" 1.00000E+00-2.00000E+00 3.00000D+00-4.00000D-01-5.00000E+01 6.00000E-03"]
    p = write_text(tmp_path / "t.uff", rec58([], ord_type=5, n_pts=3, lines=lines))
    np.testing.assert_allclose(uff.read(p).data[:, 0, 0], [1 - 2j, 3 - 0.4j, -50 + 0.006j])


def test_short_unpadded_lines_and_partial_last_line(tmp_path):
    vals = np.arange(1, 10, dtype=float)
    lines = ["  1.0 2.0 3.0", "4.0  5.0", "6.0 7.0 8.0 9.0 10.0"]  # free widths, last line part-filled
    p = write_text(tmp_path / "s.uff", rec58([], ord_type=5, n_pts=5, lines=lines))
    np.testing.assert_allclose(uff.read(p).data[:, 0, 0], vals[0::2] + 1j * np.append(vals[1::2], 10.0))


def test_latin1_header_units(tmp_path):
    text = rec58(flat(np.ones(3) + 0j), specs=((18, "Hz"), (1, "(1/N)*(m/s²)"), (0, "NONE")))
    p = write_text(tmp_path / "l.uff", text, "latin-1")
    back = uff.read(p)
    assert back.kind == "accelerance" and back.units == "SI"


def test_uneven_abscissa_triples(tmp_path):
    vals = [1.0, 0.5, -0.5, 2.5, 1.0, 0.0, 4.0, 0.0, 2.0]
    lines = ["%13.5e%20.12e%20.12e" % tuple(vals[k:k + 3]) for k in range(0, 9, 3)]
    p = write_text(tmp_path / "u.uff", rec58([], ord_type=6, even=0, n_pts=3, lines=lines))
    back = uff.read(p)
    np.testing.assert_array_equal(back.freq, [1.0, 2.5, 4.0])
    np.testing.assert_array_equal(back.data[:, 0, 0], [0.5 - 0.5j, 1.0, 2j])


def test_node_zero_and_negative_nodes(tmp_path):
    text = rec58(flat(np.ones(4) + 1j), rsp=(0, 3), ref=(-1, -2))
    back = uff.read(write_text(tmp_path / "n.uff", text))
    assert back.outputs.labels == ["0:+Z"] and back.inputs.labels == ["-1:-Y"]


def test_direction_code_zero_needs_zero_direction(tmp_path):
    p = write_text(tmp_path / "z.uff", rec58(flat(np.ones(4) + 0j), rsp=(3, 0)))
    with pytest.raises(FormatError, match="direction code 0"):
        uff.read(p)
    assert uff.read(p, zero_direction="+Y").outputs.labels == ["3:+Y"]
    assert uff.summary(p)["outputs"] == ["3:0"] and "zero_direction" in uff.summary(p)["problem"]


def test_negative_direction_in_another_record_flips_into_same_row(tmp_path):
    y = np.arange(1, 5) + 0j
    text = rec58(flat(y), rsp=(1, 1), ref=(2, 1)) + rec58(flat(2 * y), rsp=(1, -1), ref=(3, 1))
    back = uff.read(write_text(tmp_path / "s.uff", text))
    assert back.outputs.labels == ["1:+X"]
    np.testing.assert_array_equal(back.data[:, 0, 1], -2 * y)


# -------------------------------------------------------------------- units
def test_no_164_means_unknown_units(tmp_path):
    back = uff.read(write_text(tmp_path / "a.uff", rec58(flat(np.ones(4) + 0j))))
    assert back.units == "unknown" and back.kind == "accelerance"
    assert uff.summary(tmp_path / "a.uff")["units"] == "unknown"


def test_164_factors_with_d_exponents_convert_to_si(tmp_path):
    text = units164(length=1000.0, force=1.0, desc="MM") + rec58(flat(np.ones(4) + 0j))
    back = uff.read(write_text(tmp_path / "mm.uff", text))
    assert back.units == "SI"
    np.testing.assert_allclose(back.data.real, 1e-3)
    assert uff.read_units(tmp_path / "mm.uff").length == 1000.0


def test_g_label_gives_factor(tmp_path):
    text = rec58(flat(np.ones(4) + 0j), specs=((18, "Hz"), (12, "g"), (13, "N")))
    back = uff.read(write_text(tmp_path / "g.uff", text))
    np.testing.assert_allclose(back.data.real, 9.80665)


def test_inconsistent_units_label_vs_spec(tmp_path):
    text = rec58(flat(np.ones(4) + 0j), specs=((18, "Hz"), (12, "m/s"), (13, "N")))
    with pytest.raises(KindError, match="inconsistent units.*mobility"):
        uff.read(write_text(tmp_path / "i.uff", text))


def test_unknown_units_label_refused(tmp_path):
    text = rec58(flat(np.ones(4) + 0j), specs=((18, "Hz"), (12, "furlong/s^2"), (13, "N")))
    with pytest.raises(KindError, match="not an FRF unit"):
        uff.read(write_text(tmp_path / "u.uff", text))


def test_kind_required_when_file_does_not_tell(tmp_path):
    p = write_text(tmp_path / "k.uff", rec58(flat(np.ones(4) + 0j), specs=((18, "Hz"), (0, "NONE"), (0, "NONE"))))
    with pytest.raises(KindError, match="pass kind="):
        uff.read(p)
    back = uff.read(p, kind="mobility", units="mm/s/N")
    assert back.kind == "mobility" and back.units == "SI"
    np.testing.assert_allclose(back.data.real, 1e-3)


def test_kind_or_units_argument_conflicting_with_file(tmp_path):
    p = write_text(tmp_path / "c.uff", units164() + rec58(flat(np.ones(4) + 0j)))
    with pytest.raises(KindError, match="kind='receptance'"):
        uff.read(p, kind="receptance")
    with pytest.raises(KindError, match="inconsistent units"):
        uff.read(p, units="g/N")
    assert uff.read(p, units="SI").units == "SI"


def test_mixed_kinds_refused(tmp_path):
    text = rec58(flat(np.ones(4) + 0j)) + rec58(flat(np.ones(4) + 0j), ref=(3, 1),
                                                 specs=((18, "Hz"), (11, "NONE"), (13, "NONE")))
    with pytest.raises(KindError, match="different kinds"):
        uff.read(write_text(tmp_path / "m.uff", text))


# ---------------------------------------------------------------- bad input
def test_truncated_record_promises_more_points(tmp_path):
    p = write_text(tmp_path / "t.uff", rec58(flat(np.ones(4) + 0j), n_pts=40))
    with pytest.raises(FormatError, match="promises 40 points .* truncated"):
        uff.read(p)
    with pytest.raises(FormatError, match="truncated"):
        uff.summary(p)


def test_truncated_file_inside_header_or_without_delimiter(tmp_path):
    text = rec58(flat(np.ones(4) + 0j))
    with pytest.raises(FormatError, match="inside the 11-line"):
        uff.read(write_text(tmp_path / "h.uff", "\n".join(text.splitlines()[:6]) + "\n"))
    with pytest.raises(FormatError, match="no closing"):
        uff.read(write_text(tmp_path / "d.uff", "\n".join(text.splitlines()[:-1]) + "\n"))


def test_truncated_58b_payload(tmp_path):
    p = tmp_path / "b.uff"
    uff.write(make_frf(), p, binary=True)
    raw = p.read_bytes()
    cut = write_text(tmp_path / "cut.uff", raw[:len(raw) // 2])
    with pytest.raises(FormatError, match="truncated|no '    -1'|damaged"):
        uff.read(cut)


def test_58b_payload_with_crlf_bytes_read_by_count(tmp_path):
    # doubles whose bytes contain \r, \n and even a "    -1" line
    raw = (b"\r\n    -1\n\r\n\r\n\r\n    -1\n\r\n\r\n    -1\n\r\n\r\n\r\n" + b"\n" * 32)[:32]
    y = np.frombuffer(raw, dtype="<c16")
    frf = FRF(np.arange(2.0), y.reshape(2, 1, 1), ["1:+X"], ["1:+X"], "accelerance")
    p = tmp_path / "crlf.uff"
    uff.write(frf, p, binary=True)
    assert p.read_bytes().count(b"\n    -1\n") > 3
    np.testing.assert_array_equal(uff.read(p).data, frf.data)


def test_not_a_uff_file(tmp_path):
    with pytest.raises(FormatError, match="record delimiter"):
        uff.read(write_text(tmp_path / "x.uff", "hello\nworld\n"))
    with pytest.raises(FormatError, match="empty"):
        uff.read(write_text(tmp_path / "e.uff", ""))


def test_non_numeric_data_named(tmp_path):
    lines = ["   1.00000000000e+00   2.00000000000e+00   abc                 4.0"]
    with pytest.raises(FormatError, match="data line 1 holds 'abc'"):
        uff.read(write_text(tmp_path / "n.uff", rec58([], n_pts=2, lines=lines)))


def test_bad_ordinate_type(tmp_path):
    with pytest.raises(FormatError, match="ordinate data type 3"):
        uff.read(write_text(tmp_path / "o.uff", rec58([1.0, 2.0], ord_type=3, n_pts=2, lines=["1 2"])))


def test_nan_and_inf_values_refused(tmp_path):
    for bad in ("nan", "inf"):
        lines = [f"1.0 2.0 {bad} 4.0"]
        with pytest.raises(FormatError, match="not finite"):
            uff.read(write_text(tmp_path / f"{bad}.uff", rec58([], n_pts=2, lines=lines)))


def test_wrong_kind_of_dataset(tmp_path):
    nodes = "    -1\n    15\n         1         0         0         0  0.00000E+00  0.00000E+00  0.00000E+00\n    -1\n"
    with pytest.raises(FormatError, match="no FRF .*datasets 15.*read_geometry"):
        uff.read(write_text(tmp_path / "g.uff", nodes))
    psd = rec58([1.0, 2.0, 3.0], ord_type=2, func_type=9)
    with pytest.raises(FormatError, match="power spectral density"):
        uff.read(write_text(tmp_path / "p.uff", psd))


def test_non_frf_functions_skipped_with_warning(tmp_path):
    text = rec58(flat(np.ones(4) + 0j)) + rec58([1.0, 2.0, 3.0, 4.0], ord_type=2, func_type=1,
                                                  specs=((17, "s"), (12, "m/s^2"), (0, "NONE")))
    with pytest.warns(HybridFBSMWarning, match="skipped functions that are not FRFs: 1 time response"):
        back = uff.read(write_text(tmp_path / "mix.uff", text))
    assert back.shape == (4, 1, 1)


def test_duplicate_pair_with_different_data_names_both_records(tmp_path):
    text = rec58(flat(np.ones(4) + 0j)) + rec58(flat(2 * np.ones(4) + 0j))
    with pytest.raises(DofMismatchError, match="records 1 and 2 both hold the FRF 1:\\+X / 2:\\+X"):
        uff.read(write_text(tmp_path / "d.uff", text))
    same = rec58(flat(np.ones(4) + 0j)) * 2
    with pytest.warns(HybridFBSMWarning, match="same data"):
        uff.read(write_text(tmp_path / "s.uff", same))


def test_mismatched_and_non_increasing_axes(tmp_path):
    text = rec58(flat(np.ones(4) + 0j)) + rec58(flat(np.ones(5) + 0j), ref=(3, 1))
    with pytest.raises(GridError, match="frequency axes differ: record 2 has 5 lines"):
        uff.read(write_text(tmp_path / "m.uff", text))
    lines = ["%13.5e%20.12e%20.12e" % v for v in [(2.0, 1, 0), (1.0, 1, 0)]]
    with pytest.raises(GridError, match="not strictly increasing"):
        uff.read(write_text(tmp_path / "n.uff", rec58([], even=0, n_pts=2, lines=lines)))


def test_summary_reads_headers_only(tmp_path):
    lines = ["   1.00000000000e+00   2.00000000000e+00   abc                 4.0"]
    p = write_text(tmp_path / "h.uff", rec58([], n_pts=2, lines=lines))
    s = uff.summary(p)  # the data are never parsed
    assert (s["n_freq"], s["kind"], s["outputs"], s["inputs"]) == (2, "accelerance", ["1:+X"], ["2:+X"])
    with pytest.raises(FormatError):
        uff.read(p)


# ---------------------------------------------------------- local systems
def _local_cs_file(tmp_path, h_local, rot, ref_node=2):
    """Node 1 displaces in system 5 (rotation ``rot``); node 2 is global; references at ``ref_node``."""
    o = np.zeros(3)
    px, pxz = rot[:, 0], rot[:, 0] + rot[:, 2]
    cs = (f"    -1\n    18\n{5:10d}{0:10d}{0:10d}{1:10d}{1:10d}\nLOCAL\n" +
          "".join("%13.5e" % v for v in np.r_[o, px]) + "\n" + "".join("%13.5e" % v for v in pxz) + "\n    -1\n")
    nodes = ("    -1\n    15\n" + f"{1:10d}{0:10d}{5:10d}{0:10d}" + "%13.5e%13.5e%13.5e\n" % (0, 0, 0) +
             f"{2:10d}{0:10d}{0:10d}{0:10d}" + "%13.5e%13.5e%13.5e\n" % (1, 0, 0) + "    -1\n")
    recs = "".join(rec58(flat(np.array([h_local[a, b]])), n_pts=1, rsp=(1, a + 1), ref=(ref_node, b + 1))
                   for a in range(3) for b in range(3))
    return write_text(tmp_path / "cs.uff", units164() + cs + nodes + recs)


def test_local_coordinate_system_refused_kept_or_rotated(tmp_path):
    c, s = np.cos(0.3), np.sin(0.3)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    h_global = np.arange(9).reshape(3, 3) + 1j
    h_local = rot.T @ h_global  # outputs at node 1 measured in local axes
    p = _local_cs_file(tmp_path, h_local, rot)
    with pytest.raises(DofMismatchError, match="node 1 displaces in local coordinate system 5"):
        uff.read(p)
    with pytest.warns(UserWarning, match="kept local"):
        kept = uff.read(p, local_cs="keep")
    np.testing.assert_allclose(kept.data[0], h_local, atol=1e-5)
    g = uff.read(p, local_cs="global")
    np.testing.assert_allclose(g.data[0], h_global, atol=1e-4)
    assert uff.read_geometry(p).rotation(1)[0] == pytest.approx(rot, abs=1e-5)


def test_geometry_from_another_file(tmp_path):
    geo = tmp_path / "geo.uff"
    write_text(geo, "    -1\n    15\n" + f"{1:10d}{0:10d}{0:10d}{0:10d}" + "%13.5e%13.5e%13.5e\n" % (1, 2, 3)
               + "    -1\n")
    p = write_text(tmp_path / "f.uff", rec58(flat(np.ones(2) + 0j)))
    assert uff.read(p, geometry=geo).outputs[0].coord == (1.0, 2.0, 3.0)


# ------------------------------------------------------------------- modes
def test_dataset_55_round_trip_and_pyuff_reads_it(tmp_path):
    from hybridfbsm import ModalModel
    rng = np.random.default_rng(1)
    dofs = [f"{n}:{a}" for n in (1, 2, 4) for a in ("+X", "+Y", "+Z")]
    m = ModalModel([10.0, 25.5], [0.01, 0.02], rng.normal(size=(9, 2)), dofs, modal_mass=[1.5, 2.0])
    p = tmp_path / "m.uff"
    uff.write_modal(m, p)
    back = uff.read_modal(p)
    np.testing.assert_allclose(back.freq_hz, m.freq_hz, rtol=1e-5)
    np.testing.assert_allclose(back.damping, m.damping, rtol=1e-5)
    np.testing.assert_allclose(back.shapes, m.shapes, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(back.modal_mass, m.modal_mass, rtol=1e-5)
    sets = [s for s in pyuff.UFF(str(p)).read_sets() if s["type"] == 55]
    assert len(sets) == 2 and sets[1]["freq"] == pytest.approx(25.5)
    np.testing.assert_allclose(sets[0]["r3"], m.shapes[2::3, 0], rtol=1e-5, atol=1e-5)


def test_dataset_55_complex_modes(tmp_path):
    from hybridfbsm import ModalModel
    shapes = np.array([[1 + 1j], [0.5 - 0.2j], [0.0 + 0.1j]])
    m = ModalModel([40.0], [0.05], shapes, ["3:+X", "3:+Y", "3:+Z"])
    p = tmp_path / "c.uff"
    uff.write_modal(m, p)
    back = uff.read_modal(p)
    np.testing.assert_allclose(back.freq_hz, 40.0, rtol=1e-5)
    np.testing.assert_allclose(back.damping, 0.05, rtol=1e-4)
    np.testing.assert_allclose(back.shapes, shapes, atol=1e-5)


def test_pyuff_written_55_reads(tmp_path):
    p = tmp_path / "p55.uff"
    ds = pyuff.prepare_55(model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2,
                          n_data_per_node=3, r1=np.array([1.0, 2.0]), r2=np.array([0.0, 0.5]),
                          r3=np.array([-1.0, 0.25]), load_case=1, mode_n=3, freq=12.5, modal_m=0.0,
                          modal_damp_vis=0.02, modal_damp_his=0.0, node_nums=np.array([10, 11]))
    pyuff.UFF(str(p)).write_sets([ds], mode="overwrite")
    m = uff.read_modal(p)
    assert m.dofs.labels[:3] == ["10:+X", "10:+Y", "10:+Z"] and m.modal_mass is None
    np.testing.assert_allclose(m.shapes[:, 0], [1, 0, -1, 2, 0.5, 0.25])
    assert uff.mode_numbers(p) == [3]


def test_round_trip_chain_uff_hdf5_csv_uff(tmp_path):
    """A complex double FRF set with coherence through every format and back, equal to 1e-12 relative."""
    frf = make_frf(n_f=500, outs=("1:+X", "1:+Y", "2:-Z", "7:RX"), ins=("1:+X", "9:-Y"), coherence=True, df=0.125)
    first_path = tmp_path / "a.uff"
    uff.write(frf, first_path)
    first = importers.read(first_path)
    for suffix, opts in ((".h5", {}), (".csv", {"layout": "wide"}), (".uff", {})):
        p = tmp_path / f"b{suffix}"
        importers.write(first, p, **opts)
        again = importers.read(p)
        np.testing.assert_array_equal(again.data, first.data)  # each step exact
        first = again
    assert first.outputs == frf.outputs and first.kind == frf.kind and first.units == "SI"
    assert np.abs(first.data - frf.data).max() <= 1e-12 * np.abs(frf.data).max()
    np.testing.assert_allclose(first.coherence, frf.coherence, rtol=1e-12)


def test_delimiters_with_other_indentation(tmp_path):
    text = rec58(flat(np.ones(3) + 1j)).replace("    -1", "-1")
    back = uff.read(write_text(tmp_path / "d.uff", text))
    assert back.shape == (3, 1, 1)


def test_acoustic_frf_is_not_a_mechanical_kind(tmp_path):
    text = rec58(flat(np.ones(3) + 0j), specs=((18, "Hz"), (15, "NONE"), (13, "NONE")))
    with pytest.raises(KindError, match="pressure over excitation force, not a motion over force"):
        uff.read(write_text(tmp_path / "p.uff", text), kind="accelerance")


def test_summary_reports_header_level_problems(tmp_path):
    text = rec58(flat(np.ones(4) + 0j)) + rec58(flat(np.ones(5) + 0j), ref=(3, 1)) + rec58(
        flat(np.ones(4) + 0j), rsp=(4, 1), ref=(3, 1))
    s = uff.summary(write_text(tmp_path / "g.uff", text))
    assert "frequency axes differ" in s["problem"] and s["missing_pairs"] == 1 and s["n_functions"] == 3


def test_pyuff_single_precision_file(tmp_path):
    x = np.arange(0, 50.0, 0.25)
    y = (np.cos(x) + 1j * np.sin(x)).astype(np.complex64)
    p = tmp_path / "single.uff"
    pyuff.UFF(str(p)).write_sets([_pyuff_frf(3, -1, 4, 2, y, x, ord_type=5)], mode="add", force_double=False)
    assert uff.read_headers(p)[0].ord_type == 5
    back = uff.read(p)
    assert back.outputs.labels == ["3:-X"] and back.inputs.labels == ["4:+Y"]
    np.testing.assert_allclose(back.data[:, 0, 0], y, rtol=1e-5, atol=1e-5)


def test_summaries_are_json(tmp_path):
    import json
    frf = make_frf(coherence=True)
    for name in ("a.uff", "a.h5", "a.csv"):
        importers.write(frf, tmp_path / name)
        s = json.loads(json.dumps(importers.summary(tmp_path / name)))
        assert s["n_freq"] == 64 and s["outputs"] == ["1:+X", "2:-Y", "3:+Z"] and s["kind"] == "accelerance"


def test_ragged_csv_row_is_one_line_error(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0,7\n")
    with pytest.raises(FormatError) as exc:
        importers.read(p)
    assert "\n" not in str(exc.value) and str(p) in str(exc.value)


def test_delimiters_of_mixed_indentation_in_one_file(tmp_path):
    # a 164 closed by "-1" then a 58 with "    -1": the first delimiter must not be skipped
    text = units164(length=1000.0).replace("    -1", "-1") + rec58(flat(np.ones(3) + 0j))
    back = uff.read(write_text(tmp_path / "mixed.uff", text))
    np.testing.assert_allclose(back.data.real, 1e-3)  # 164 applied: it was read as its own record
    assert [h.record for h in uff.read_headers(tmp_path / "mixed.uff")] == [2]


def test_geometry_from_a_file_in_other_length_units(tmp_path):
    mm = units164(length=1000.0, desc="MM")
    cyl = (f"    -1\n    18\n{3:10d}{1:10d}{0:10d}{1:10d}{1:10d}\nCYL\n" + "%13.5e" * 6 % (0, 0, 0, 1, 0, 0) + "\n"
           + "%13.5e" * 3 % (1, 0, 1) + "\n    -1\n")
    nodes = ("    -1\n    15\n" + f"{1:10d}{0:10d}{0:10d}{0:10d}" + "%13.5e%13.5e%13.5e\n" % (100, 200, 300)
             + f"{2:10d}{3:10d}{0:10d}{0:10d}" + "%13.5e%13.5e%13.5e\n" % (500, 90, 20) + "    -1\n")
    geo = write_text(tmp_path / "geo_mm.uff", mm + cyl + nodes)
    p = write_text(tmp_path / "f.uff", units164() + rec58(flat(np.ones(2) + 0j), rsp=(1, 1), ref=(2, 1)))
    back = uff.read(p, geometry=geo)
    assert back.outputs[0].coord == pytest.approx((0.1, 0.2, 0.3))
    assert back.inputs[0].coord == pytest.approx((0.0, 0.5, 0.02), abs=1e-12)  # r, z scaled; theta kept


def test_single_line_frequency_kept_exactly(tmp_path):
    frf = FRF(np.array([12.3456789]), np.ones((1, 1, 1)) + 1j, ["1:+X"], ["1:+X"], "accelerance")
    p = tmp_path / "one.uff"
    uff.write(frf, p, binary=True)
    assert uff.read(p).freq[0] == 12.3456789
    with pytest.warns(UserWarning, match="not exactly representable"):
        uff.write(frf, tmp_path / "one_ascii.uff")


def test_partly_missing_coherence_not_written_with_warning(tmp_path):
    frf = make_frf(coherence=True)
    coh = frf.coherence.copy()
    coh[5, 0, 0] = np.nan
    p = tmp_path / "c.uff"
    with pytest.warns(UserWarning, match=r"coherence of 1:\+X / 1:\+X is not finite at 2.5 Hz"):
        uff.write(frf.replace(coherence=coh), p)
    back = uff.read(p)
    assert np.isnan(back.coherence[:, 0, 0]).all() and np.isfinite(back.coherence[:, 1:]).all()


def test_local_system_rotated_on_both_sides_of_a_driving_point(tmp_path):
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])
    h_global = np.arange(9).reshape(3, 3) + 1j * np.eye(3)
    h_local = rot.T @ h_global @ rot  # response and reference both at node 1, in its local axes
    g = uff.read(_local_cs_file(tmp_path, h_local, rot, ref_node=1), local_cs="global")
    assert g.outputs.labels == g.inputs.labels == ["1:+X", "1:+Y", "1:+Z"]
    np.testing.assert_allclose(g.data[0], h_global, atol=1e-4)


def test_sel_by_labels_then_write_keeps_every_coordinate(tmp_path):
    """Issue: a selection by label strings lost the DOF coordinates, so the UFF written from it had no geometry."""
    h = importers.read("sample_data/hull_measured.uff")
    want = {d.node: d.coord for d in list(h.outputs) + list(h.inputs)}
    assert all(c is not None for c in want.values())
    part = h.sel(outputs=[d.label for d in h.outputs][1:], inputs=[d.label for d in h.inputs])
    p = tmp_path / "part.uff"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importers.write(part, p)
    back = importers.read(p)
    assert back.outputs.labels == [d.label for d in h.outputs][1:]
    for d in list(back.outputs) + list(back.inputs):
        assert d.coord == pytest.approx(want[d.node], abs=1e-12), d.label
    # reading a subset by label keeps them too, as the HDF5 reader does
    sub = importers.read("sample_data/hull_measured.uff", outputs=["1015:+X"], inputs=[h.inputs[0].label])
    assert sub.outputs[0].coord == want[1015]

