"""predicted.uff / predicted.h5 / bearing_forces.csv in the report folder, read back by our readers,
pyuff and inspect."""
import subprocess
import sys

import numpy as np
import pytest
import pyuff

from hybridfbsm import importers, report
from hybridfbsm.errors import UnreliableDofWarning
from hybridfbsm.pipeline.runner import run


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    with pytest.warns(UnreliableDofWarning, match="thrust seat"):
        res = run("sample_data/shaft_hull_tilt_job.toml")
    out = tmp_path_factory.mktemp("rep") / "report"
    report.render(res, out, workers=1)
    return res, out


def test_predicted_files_round_trip(written):
    res, out = written
    ex = res.export
    assert len(ex.predicted.outputs) == len(res.setup.test_outputs) + 2   # the job's two [output] export DOFs
    np.testing.assert_allclose(ex.predicted.data[:, :len(res.setup.test_outputs)], res.prediction.frf.data,
                               rtol=1e-10, atol=0)
    for name in ("predicted.uff", "predicted.h5"):
        back = importers.read(out / name)
        assert back.outputs.labels == ex.predicted.outputs.labels and back.kind == ex.predicted.kind
        np.testing.assert_allclose(back.data, ex.predicted.data, rtol=1e-9,
                                   atol=1e-9 * np.abs(ex.predicted.data).max())
    sets = pyuff.UFF(str(out / "predicted.uff")).read_sets()
    d58 = [s for s in sets if s["type"] == 58]
    assert len(d58) == ex.predicted.data.shape[1] * ex.predicted.data.shape[2]
    assert any(s["type"] == 2411 for s in sets)               # geometry
    first = d58[0]
    np.testing.assert_allclose(first["data"], ex.predicted.data[:, 0, 0], rtol=1e-9)
    forces = np.loadtxt(out / "bearing_forces.csv", delimiter=",", skiprows=1)
    k0 = next(iter(ex.forces))
    np.testing.assert_allclose(forces[:, 1] + 1j * forces[:, 2], ex.forces[k0][:, 0], rtol=1e-10)


def test_inspect_reads_the_export(written):
    _, out = written
    for name in ("predicted.uff", "predicted.h5"):
        run = subprocess.run([sys.executable, "-m", "hybridfbsm", "inspect", str(out / name)],
                             capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        assert "accelerance" in run.stdout.lower()
