"""Modal fits: table + shapes (CSV or UFF 55) to a ModalModel; writers; bad input."""
from __future__ import annotations

import numpy as np
import pytest

from hybridfbsm import ModalModel, importers
from hybridfbsm.errors import DofMismatchError, FormatError
from hybridfbsm.importers import modal_fit, uff


def make_model(complex_shapes=False, mass=True):
    rng = np.random.default_rng(4)
    dofs = [f"{n}:{a}" for n in (1, 2) for a in ("+X", "+Y", "+Z")]
    phi = rng.normal(size=(6, 3))
    if complex_shapes:
        phi = phi + 1j * rng.normal(size=(6, 3))
    return ModalModel([12.0, 30.5, 71.25], [0.01, 0.02, 0.015], phi, dofs,
                      modal_mass=[1.0, 2.0, 0.5] if mass else None)


def test_table_and_csv_shapes(tmp_path):
    m = make_model()
    table = tmp_path / "fit.csv"
    shapes = modal_fit.write(m, table)
    assert shapes.name == "fit_shapes.csv"
    back = importers.read_modal(table)  # finds fit_shapes.csv beside the table
    np.testing.assert_array_equal(back.freq_hz, m.freq_hz)
    np.testing.assert_array_equal(back.damping, m.damping)
    np.testing.assert_array_equal(back.shapes, m.shapes)
    np.testing.assert_array_equal(back.modal_mass, m.modal_mass)
    assert back.dofs == m.dofs
    f = np.linspace(1, 100, 50)
    np.testing.assert_allclose(back.frf(f).data, m.frf(f).data)


def test_complex_shapes_csv(tmp_path):
    m = make_model(complex_shapes=True, mass=False)
    table = tmp_path / "c.csv"
    importers.write_modal(m, table)
    assert "1_im" in (tmp_path / "c_shapes.csv").read_text().splitlines()[0]
    back = importers.read_modal(table)
    np.testing.assert_array_equal(back.shapes, m.shapes)
    assert back.modal_mass is None


def test_hand_written_table_with_percent_damping_and_uff_shapes(tmp_path):
    m = make_model(mass=False)
    shapes = tmp_path / "modes.uff"
    uff.write_modal(m, shapes, numbers=[4, 5, 6])
    table = tmp_path / "t.csv"
    table.write_text("mode,frequency_hz,damping_pct\n6,71.3,1.5\n4,12.0,1.0\n")
    with pytest.warns(UserWarning, match="modes \\[5\\] are not in the table"):
        back = modal_fit.read(table, shapes)
    np.testing.assert_array_equal(back.freq_hz, [71.3, 12.0])
    np.testing.assert_allclose(back.damping, [0.015, 0.01])
    np.testing.assert_allclose(back.shapes, m.shapes[:, [2, 0]], rtol=1e-5, atol=1e-5)


def test_frequency_mismatch_with_uff_shapes(tmp_path):
    shapes = tmp_path / "modes.uff"
    uff.write_modal(make_model(), shapes)
    table = tmp_path / "t.csv"
    table.write_text("mode,freq_hz,damping\n1,15.0,0.01\n")
    with pytest.raises(FormatError, match="mode 1 is at 12 Hz but the table .* gives 15 Hz"):
        modal_fit.read(table, shapes)
    with pytest.warns(UserWarning, match="left out"):
        assert modal_fit.read(table, shapes, freq_tol=0.5).n_modes == 1


def test_missing_mode_shape(tmp_path):
    m = make_model()
    modal_fit.write_shapes(m, tmp_path / "s.csv")
    table = tmp_path / "t.csv"
    table.write_text("mode,freq_hz,damping\n1,12,0.01\n9,99,0.01\n")
    with pytest.raises(DofMismatchError, match="no shape for mode 9"):
        modal_fit.read(table, tmp_path / "s.csv")


def test_extra_shapes_warned(tmp_path):
    modal_fit.write_shapes(make_model(), tmp_path / "s.csv")
    table = tmp_path / "t.csv"
    table.write_text("mode,freq_hz,damping\n2,30.5,0.02\n")
    with pytest.warns(UserWarning, match="modes \\[1, 3\\] are not in the table"):
        assert modal_fit.read(table, tmp_path / "s.csv").n_modes == 1


@pytest.mark.parametrize("text, match", [
    ("mode,freq_hz\n1,10\n", "missing columns \\['damping'\\]"),
    ("mode,freq_hz,damping\n1,ten,0.01\n", "row 1, column 'freq_hz': 'ten' is not a number"),
    ("mode,freq_hz,damping\n1,10,0.01\n1,20,0.01\n", "distinct integers"),
    ("mode,freq_hz,damping\n1,10,1.5\n", "damping ratio 1.5"),
    ("mode,freq_hz,damping\n1,-10,0.01\n", "negative frequency"),
    ("mode,freq_hz,damping,modal_mass_kg\n1,10,0.01,0\n", "modal masses must be > 0"),
    ("mode,freq_hz,damping\n", "no rows"),
])
def test_bad_tables(tmp_path, text, match):
    table = tmp_path / "t.csv"
    table.write_text(text)
    with pytest.raises(FormatError, match=match):
        modal_fit.read_table(table)


def test_bad_shapes(tmp_path):
    s = tmp_path / "s.csv"
    s.write_text("dof,1\n1:+X,0.5\n1:X,0.2\n")
    with pytest.raises(DofMismatchError, match="appears twice"):
        modal_fit.read_shapes(s)
    s.write_text("dof,first\n1:+X,0.5\n")
    with pytest.raises(FormatError, match="'first' is not a mode number"):
        modal_fit.read_shapes(s)
    s.write_text("node,1\n1,0.5\n")
    with pytest.raises(FormatError, match="missing the 'dof' column"):
        modal_fit.read_shapes(s)
    table = tmp_path / "t.csv"
    table.write_text("mode,freq_hz,damping\n1,10,0.01\n")
    with pytest.raises(FileNotFoundError, match="pass shapes="):
        modal_fit.read(table)


def test_uff_55_errors(tmp_path):
    p = tmp_path / "f.uff"
    p.write_text("    -1\n    15\n         1         0         0         0  0.0E+00  0.0E+00  0.0E+00\n    -1\n")
    with pytest.raises(FormatError, match="no mode shape \\(dataset 55\\)"):
        importers.read_modal(p)
    m = make_model()
    q = tmp_path / "m.uff"
    uff.write_modal(m, q)
    text = q.read_text().replace("         1         2         2         8         2         3",
                                 "         1         1         2         8         2         3", 1)
    q.write_text(text)
    with pytest.raises(FormatError, match="analysis type 1 .* not a mode shape"):
        importers.read_modal(q)


def test_rotations_written_as_six_values(tmp_path):
    dofs = ["1:+X", "1:+Y", "1:+Z", "1:+RX", "1:+RY", "1:-RZ"]
    m = ModalModel([5.0], [0.0], np.arange(1, 7, dtype=float).reshape(6, 1), dofs)
    p = tmp_path / "r.uff"
    importers.write_modal(m, p)
    back = importers.read_modal(p)
    assert back.dofs.labels == ["1:+X", "1:+Y", "1:+Z", "1:+RX", "1:+RY", "1:+RZ"]
    np.testing.assert_allclose(back.shapes[:, 0], [1, 2, 3, 4, 5, -6])
