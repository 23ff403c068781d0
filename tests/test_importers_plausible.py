"""The importers' plausibility check: one absurd cell is refused, real FRFs never are."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import FRF, importers
from hybridfbsm.errors import FormatError
from hybridfbsm.importers import _io

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


@pytest.mark.parametrize("name", ["hull_measured.uff", "hull_measured.h5", "assembly_test.uff",
                                  "assembly_test.csv"])
def test_bundled_sample_files_pass(name):
    assert importers.read(SAMPLE / name).data.shape[0] > 0


def test_lightly_damped_free_free_receptance_passes():
    # worst realistic case of the factor's note: a rigid-body 1/omega^2 term over four decades plus a mode at
    # 1 Hz with damping ratio 1e-5 hit on its line: about 6e9 times the median, below the 1e12 refused
    f = np.unique(np.r_[np.linspace(0.1, 1000.0, 20000), 1.0])
    w, wn = 2 * np.pi * f, 2 * np.pi * 1.0
    h = -1 / w**2 + 1 / (wn**2 - w**2 + 2j * 1e-5 * wn * w)
    assert np.abs(h).max() / np.median(np.abs(h)) > 1e9
    frf = FRF(f, h[:, None, None], ["1:+X"], ["1:+X"], "receptance")
    _io.check_plausible(frf.data, frf.freq, frf.outputs, frf.inputs, "x")


def _corrupt_csv(src: Path, dst: Path, freq: str, column: str, value: str) -> None:
    """Copy ``src`` with the cell at the line of ``freq`` in the named column set to ``value``."""
    lines = src.read_text().splitlines(keepends=True)
    head = next(k for k, t in enumerate(lines) if t.startswith("freq_hz"))
    col = lines[head].rstrip("\n").split(",").index(column)
    row = next(k for k, t in enumerate(lines) if t.split(",", 1)[0] == freq)
    cells = lines[row].rstrip("\n").split(",")
    cells[col] = value
    lines[row] = ",".join(cells) + "\n"
    dst.write_text("".join(lines))


def test_one_absurd_csv_cell_is_refused_naming_file_pair_and_frequency(tmp_path):
    bad = tmp_path / "huge.csv"
    _corrupt_csv(SAMPLE / "assembly_test.csv", bad, "48.25", "im(shaft/1:+X;shaft/1:+Y)", "1e30")
    with pytest.raises(FormatError) as exc:
        importers.read(bad)
    msg = str(exc.value)
    assert msg.startswith(f"{bad}: shaft/1:+X / shaft/1:+Y at 48.25 Hz: |value| 1e+30") and "\n" not in msg


@pytest.mark.parametrize("suffix", [".uff", ".h5", ".csv"])
def test_one_absurd_value_refused_in_every_format(tmp_path, suffix):
    h = importers.read(SAMPLE / "hull_measured.h5")
    data = h.data.copy()
    data[400, 7, 3] = 1e30 * data[400, 7, 3] / abs(data[400, 7, 3])
    p = tmp_path / f"bad{suffix}"
    importers.write(h.replace(data=data), p)
    pair = f"(hull/)?{re.escape(h.outputs[7].label)} / (hull/)?{re.escape(h.inputs[3].label)}"  # UFF: no group
    with pytest.raises(FormatError, match=f"{pair} at {h.freq[400]:g} Hz: " + re.escape("|value| 1e+30")):
        importers.read(p)
    # the same value 1e3 times too large (a plausible unit slip) is not what this check refuses
    data[400, 7, 3] *= 1e-27
    importers.write(h.replace(data=data), p)
    assert importers.read(p).shape == h.shape


def test_missing_pairs_and_zero_pairs_do_not_trip():
    freq = np.linspace(1.0, 10.0, 10)
    data = np.ones((10, 2, 2), complex)
    data[:, 0, 1] = np.nan  # missing everywhere
    data[:, 1, 0] = 0.0  # a pair that is zero (no coupling)
    data[3, 1, 0] = 5.0  # a real value in it, on the scale of the other pairs
    _io.check_plausible(data, freq, FRF(freq, data, ["1:+X", "2:+X"], ["1:+X", "2:+X"]).outputs,
                        FRF(freq, data, ["1:+X", "2:+X"], ["1:+X", "2:+X"]).inputs, "x")
