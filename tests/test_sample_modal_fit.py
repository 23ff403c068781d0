"""The sample's modal file is a real fit of the sample test by hybridfbsm.modal_id, reproduced exactly.

Independent truths: a fresh run of the generator's fit on the stored test file
(the same files, every number to 1e-7: the BLAS thread count changes the fit's
sums in the last digits), and the assembly truth's modes (assembly_truth.json),
which the estimator never sees.
"""
import json
import re
import shutil
from pathlib import Path

import numpy as np
from job_stub import sample_generator

from hybridfbsm import importers

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def _generator():
    return sample_generator()


def _same_text_and_numbers(got: Path, ref: Path, rtol: float = 1e-7):
    """Files equal word for word, numbers to ``rtol`` (relative; a small absolute floor for zeros)."""
    a, b = re.split(r"[\s,]+", got.read_text()), re.split(r"[\s,]+", ref.read_text())
    assert len(a) == len(b), ref.name
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        if x == y:
            continue
        try:
            fx, fy = float(x), float(y)
        except ValueError:
            raise AssertionError(f"{ref.name}: word {k}: {x!r} != {y!r}") from None
        assert abs(fx - fy) <= rtol * max(abs(fy), 1e-12), f"{ref.name}: word {k}: {x} != {y}"


def test_stored_modal_fit_is_regenerated_exactly_from_the_stored_test(tmp_path):
    shutil.copy(SAMPLE / "assembly_test.uff", tmp_path)
    est = _generator().write_modal_fit(tmp_path)
    for name in ("assembly_modal.uff", "assembly_modal.csv", "assembly_modal_shapes.csv"):
        _same_text_and_numbers(tmp_path / name, SAMPLE / name)
    np.testing.assert_allclose(importers.read_modal(SAMPLE / "assembly_modal.csv").freq_hz, est.frequency_hz,
                               rtol=1e-7)
    # UFF 55 keeps 6 significant digits of the frequency (importers.uff.write_modal)
    np.testing.assert_allclose(importers.read_modal(SAMPLE / "assembly_modal.uff").freq_hz, est.frequency_hz,
                               rtol=5e-6)


def test_every_fitted_mode_is_a_true_mode_the_test_excites():
    truth = json.loads((SAMPLE / "assembly_truth.json").read_text())
    visible = np.array(truth["test_visible_modes_hz"])
    fit = importers.read_modal(SAMPLE / "assembly_modal.csv")
    nearest = np.abs(visible[None, :] - fit.freq_hz[:, None]).min(axis=1)
    assert fit.n_modes >= 10
    assert np.all(nearest <= 2e-3 * fit.freq_hz), np.round(nearest, 3)
    assert np.all((fit.damping > 0.005) & (fit.damping < 0.03))


def test_window_corrected_test_modes_carry_the_truth_damping():
    """The assembly test was measured with an exponential window (assembly_truth.json): with its decay
    taken out, the damping of the identified modes is the truth's."""
    from hybridfbsm.modal_id import identify_modes

    truth = json.loads((SAMPLE / "assembly_truth.json").read_text())
    visible, zeta = np.array(truth["test_visible_modes_hz"]), np.array(truth["test_visible_modes_damping"])
    est = identify_modes(importers.read(SAMPLE / "assembly_test.uff"), band=(20.0, 60.0), weighting="rms",
                         window_decay=truth["window_sigma_per_s"])
    near = np.abs(visible[None, :] - est.frequency_hz[:, None]).argmin(axis=1)
    assert est.n_modes >= 5
    np.testing.assert_allclose(est.damping, zeta[near], rtol=0.03)
