"""The uncertainty bands exported: predicted.h5 datasets std / lower_95 / upper_95 and the frequency-band CSVs.

Truth: a file round trip of the uncertainty stage's own arrays (read back with h5py and pandas, independently of
our writer), placed on the exported rows by DOF label; rows without a band ([output] export extras) are NaN.
"""
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

from hybridfbsm import importers
from hybridfbsm.pipeline.runner import run

JOB = Path(__file__).resolve().parents[2] / "sample_data" / "shaft_hull_job.toml"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    res = run(JOB)
    out = tmp_path_factory.mktemp("export")
    paths = res.export.write(out, res.uncertainty)
    return res, out, paths


def test_predicted_h5_carries_std_and_95_percent_magnitudes_per_value(written):
    res, out, paths = written
    u, pred = res.uncertainty, res.export.predicted
    assert [p.name for p in paths] == ["predicted.uff", "predicted.h5", "bearing_forces.csv",
                                       "mode_frequency_bands.csv", "peak_frequency_bands.csv"]
    with h5py.File(out / "predicted.h5", "r") as f:
        std, lo, hi = f["std"][()], f["lower_95"][()], f["upper_95"][()]
        assert f["std"].attrs["level"] == 0.95 and f["upper_95"].attrs["units"] == f["data"].attrs["units"]
    assert std.shape == lo.shape == hi.shape == pred.data.shape
    rows = [u.frf.outputs.index(d.full_label if d.full_label in u.frf.outputs else d.label) for d in pred.outputs]
    cols = [u.frf.inputs.index(d.full_label if d.full_label in u.frf.inputs else d.label) for d in pred.inputs]
    np.testing.assert_array_equal(std, u.frf.std[:, rows][:, :, cols])
    np.testing.assert_array_equal(lo, u.band.lower[:, rows][:, :, cols])
    np.testing.assert_array_equal(hi, u.band.upper[:, rows][:, :, cols])
    mag = np.abs(pred.data)
    assert np.all(lo <= mag * (1 + 1e-12)) and np.all(mag <= hi * (1 + 1e-12))
    assert np.all(std > 0)
    back = importers.read(out / "predicted.h5")  # the FRF reader still reads the file
    np.testing.assert_allclose(back.data, pred.data, rtol=1e-12)


def test_an_exported_row_without_a_band_is_nan(written):
    res, out, _ = written
    from dataclasses import replace

    from hybridfbsm.dofs import Dof, DofTable

    ex = res.export
    extra = replace(ex.predicted, data=np.concatenate([ex.predicted.data, ex.predicted.data[:, :1]], axis=1),
                    outputs=DofTable(list(ex.predicted.outputs) + [Dof.parse("shaft/99:+X")]))
    std, lo, hi = replace(ex, predicted=extra).band_arrays(res.uncertainty)
    assert np.isnan(std[:, -1]).all() and np.isnan(lo[:, -1]).all() and np.isnan(hi[:, -1]).all()
    assert np.isfinite(std[:, :-1]).all()


def test_frequency_band_csvs(written):
    res, out, _ = written
    u = res.uncertainty
    modes = pd.read_csv(out / "mode_frequency_bands.csv")
    assert modes["tag"].tolist() == [m["tag"] for m in u.modes]
    for m, (_, row) in zip(u.modes, modes.iterrows(), strict=True):
        if m["half_width_percent"] is None:
            assert np.isnan(row["freq_low_hz"])
            continue
        assert row["freq_low_hz"] == pytest.approx(m["model_freq_hz"] * (1 - m["half_width_percent"] / 100), rel=1e-9)
        assert row["freq_high_hz"] == pytest.approx(m["model_freq_hz"] * (1 + m["half_width_percent"] / 100), rel=1e-9)
    peaks = pd.read_csv(out / "peak_frequency_bands.csv")
    np.testing.assert_allclose(peaks["frequency_hz"], u.peaks.frequency, rtol=1e-9)
    np.testing.assert_allclose(peaks[["freq_low_hz", "freq_high_hz"]], u.peaks.frequency_band, rtol=1e-9)
