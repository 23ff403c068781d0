"""Operational spectra (hybridfbsm.importers.operational): write then read through UFF 58, CSV and HDF5."""
import numpy as np
import pytest

from hybridfbsm.errors import FormatError
from hybridfbsm.importers import operational as op

CHANNELS = ["1001:+Y", "1002:+Y", "101:+X", "1011:-X", "102:+Z"]


def _data(axis="order", spectrum="order", reference="", variance=True):
    rng = np.random.default_rng(3)
    shape = (3, 4, len(CHANNELS))
    d = (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) * 0.01
    if spectrum == "autopower":
        d = np.abs(d) ** 2 + 0j
    x = [1.0, 5.0, 10.0, 15.0] if axis == "order" else [12.25, 40.5, 77.0, 120.75]
    var = np.abs(d) * 1e-4 if variance else None
    return op.OperationalData([300.0, 360.0, 420.0], axis, x, CHANNELS, d, spectrum=spectrum, reference=reference,
                              variance=var, source="round trip")


@pytest.mark.parametrize("suffix,unit", [(".uff", "g"), (".uff", "m/s^2"), (".csv", "g"), (".csv", "mm/s^2"),
                                         (".h5", "g"), (".h5", "m/s^2")])
@pytest.mark.parametrize("kind", ["order", "spectrum", "cross"])
def test_round_trip(tmp_path, suffix, unit, kind):
    axis = "order" if kind == "order" else "frequency"
    a = _data(axis, kind, reference="1001:+Y" if kind == "cross" else "")
    path = tmp_path / f"op{suffix}"
    op.write(a, path, unit=unit)
    b = op.read(path)
    # UFF stores the values with 12 decimals (E20.12) and the abscissa with 6 digits (E13.5)
    rtol = 1e-11 if suffix == ".uff" else 1e-14
    assert b.channels.labels == CHANNELS and b.axis == axis and b.spectrum == kind
    assert b.unit == unit and b.quantity == "acceleration" and b.reference == a.reference
    np.testing.assert_allclose(b.speeds_rpm, a.speeds_rpm)
    np.testing.assert_allclose(b.x, a.x, rtol=1e-6)
    np.testing.assert_allclose(b.data, a.data, rtol=rtol, atol=rtol * np.abs(a.data).max())
    np.testing.assert_allclose(b.variance, a.variance, rtol=rtol, atol=rtol * a.variance.max())
    np.testing.assert_allclose(b.freq_hz, a.freq_hz, rtol=1e-6)
    b.require_phase()                                 # complex spectra pass


def test_units_are_si_inside(tmp_path):
    a = _data(variance=False)
    op.write(a, tmp_path / "g.csv", unit="g")
    text = (tmp_path / "g.csv").read_text().splitlines()
    row = text[text.index("speed_rpm,order,channel,re,im") + 1].split(",")
    assert float(row[3]) == pytest.approx(a.data[0, 0, 0].real / 9.80665, rel=1e-14)
    assert op.read(tmp_path / "g.csv").variance is None


@pytest.mark.parametrize("suffix", [".uff", ".csv", ".h5"])
def test_autopower_is_read_but_refused_for_inversion(tmp_path, suffix):
    a = _data(spectrum="autopower", variance=False)
    op.write(a, tmp_path / f"p{suffix}", unit="g")
    b = op.read(tmp_path / f"p{suffix}")
    assert b.spectrum == "autopower"
    np.testing.assert_allclose(b.data.real, a.data.real, rtol=1e-11)
    with pytest.raises(FormatError, match="phase reference"):
        b.require_phase()


def test_sel_orders_channels():
    a = _data()
    b = a.sel(["101:+X", "1011:+X"])                 # a channel asked with the other sign comes negated
    np.testing.assert_array_equal(b.data[..., 0], a.data[..., 2])
    np.testing.assert_array_equal(b.data[..., 1], -a.data[..., 3])
    assert b.channels.labels == ["101:+X", "1011:+X"]  # the negated data carry the asked direction
    back = b.sel(["1011:-X"])  # and selecting the stored direction again gives the stored data
    np.testing.assert_array_equal(back.data[..., 0], a.data[..., 3])
    assert back.channels.labels == ["1011:-X"]


def test_bad_inputs_name_the_fault(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("# unit = furlongs\nspeed_rpm,order,channel,re,im\n300,1,1001:+Y,1,0\n")
    with pytest.raises(FormatError, match="furlongs"):
        op.read(p)
    p.write_text("# unit = g\nspeed_rpm,order,channel,re,im\n300,1,1001:+Y,1,0\n300,5,1002:+Y,1,0\n")
    with pytest.raises(FormatError, match="no value for channel"):
        op.read(p)
    p.write_text("# unit = g\nspeed_rpm,order,channel,re,im\n300,1,1001:+Y,x,0\n")
    with pytest.raises(FormatError, match="row 3"):
        op.read(p)
    with pytest.raises(FormatError, match="shape"):
        op.OperationalData([300.0], "order", [1.0], CHANNELS, np.zeros((1, 2, 5)))
    with pytest.raises(FormatError, match="suffix|must be"):
        op.write(_data(), tmp_path / "x.txt")
    uff = tmp_path / "frf.uff"
    op.write(_data(), uff, unit="g")
    uff.write_text(uff.read_text().replace("   27         1", "    4         1"))
    with pytest.raises(FormatError, match="function type 4"):
        op.read(uff)
