"""A job reads of an HDF5 hull only the band and the channels it uses (hybridfbsm.pipeline.job_hull).

Truth: the same job on a file that holds only those channels and lines
(the sample's hull_measured.h5), read whole. A larger file (the sample's
channels plus unrelated sensors and impacts, and lines beyond the band)
must give the same hull FRF, coherence and prediction.
"""
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import FRF, importers
from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.pipeline import runner
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.result import JobResult

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data"


def _bigger(path: Path) -> None:
    """The sample HDF5 hull with 7 extra sensors, 4 extra impacts and lines up to 300 Hz (all random)."""
    small = importers.read(SAMPLE / "hull_measured.h5")
    rng = np.random.default_rng(1)
    extra_o = [Dof(2001 + k // 3, k % 3, 1, "", (0.1 * k, 0.9, 1.0 + k)) for k in range(7)]
    extra_i = [Dof(3001 + k, k % 2, -1, "", (0.9, 0.1 * k, 2.0 + k)) for k in range(4)]
    # the extras interleaved with the sample's channels, not after them
    outs = [*small.outputs[:5], *extra_o[:4], *small.outputs[5:], *extra_o[4:]]
    ins = [extra_i[0], *small.inputs[:9], *extra_i[1:3], *small.inputs[9:], extra_i[3]]
    df = small.freq[1] - small.freq[0]
    freq = np.concatenate([small.freq, small.freq[-1] + df * np.arange(1, 201)])
    shape = (len(freq), len(outs), len(ins))
    data = (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)).astype(np.complex64).astype(complex)
    coh = np.round(rng.uniform(0.5, 1.0, shape), 4)
    io = [outs.index(d) for d in small.outputs]
    ii = [ins.index(d) for d in small.inputs]
    n = len(small.freq)
    data[:n, np.array(io)[:, None], np.array(ii)[None, :]] = small.data
    coh[:n, np.array(io)[:, None], np.array(ii)[None, :]] = small.coherence
    importers.write(FRF(freq, data, DofTable(outs), DofTable(ins), "accelerance", coherence=coh), path,
                    dtype="complex64")


def _job(tmp_path: Path, hull: Path, f_min: float) -> Path:
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    text = text.replace('file = "hull_measured.uff"', f'file = "{hull}"')
    text = text.replace('coherence_file = "hull_measured.h5"', f'coherence_file = "{hull}"')
    text = text.replace("f_min = 2.0 ", f"f_min = {f_min} ")
    for name in ("propeller_shaft.toml", "assembly_test.uff", "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{SAMPLE / name}"')
    path = tmp_path / f"job_{hull.stem}_{f_min}.toml"
    path.write_text(text)
    return path


def _run(job: Path, names=("inputs", "setup", "prediction")) -> JobResult:
    return runner.run_stages(load_job(job), [s for s in runner.STAGES if s.field in names])


@pytest.mark.parametrize("f_min", [2.0, 2.1])   # on a line, between two lines
def test_subset_read_equals_whole_read(tmp_path, f_min):
    big = tmp_path / "hull_big.h5"
    _bigger(big)
    ref = _run(_job(tmp_path, SAMPLE / "hull_measured.h5", f_min))
    got = _run(_job(tmp_path, big, f_min))
    h_ref, h_got = ref.inputs.hull_frf, got.inputs.hull_frf
    assert h_got.outputs.labels == h_ref.outputs.labels and h_got.inputs.labels == h_ref.inputs.labels
    np.testing.assert_array_equal(h_got.freq, h_ref.freq)
    np.testing.assert_array_equal(h_got.data, h_ref.data)
    np.testing.assert_array_equal(h_got.coherence, h_ref.coherence)
    p_ref, p_got = ref.prediction.frf, got.prediction.frf
    np.testing.assert_allclose(p_got.data, p_ref.data, rtol=1e-12, atol=0)


def test_coherence_from_subset(tmp_path):
    """The uncertainty stage's coherence, read from the larger file, equals the sample file's."""
    from hybridfbsm.pipeline.stages.uncertainty import _coherence_from

    big = tmp_path / "hull_big.h5"
    _bigger(big)
    res = _run(_job(tmp_path, SAMPLE / "hull_measured.h5", 2.0), ("inputs",))
    hull = res.inputs.hull_frf
    got = _coherence_from(res.job, hull, big)
    ref = _coherence_from(res.job, hull, SAMPLE / "hull_measured.h5")
    np.testing.assert_array_equal(got, ref)


def test_band_beyond_the_file_names_the_files_lines(tmp_path):
    """A band the HDF5 hull does not cover: the error gives the file's own lines (0-300 Hz), not the part read."""
    from hybridfbsm.errors import GridError

    big = tmp_path / "hull_big.h5"
    _bigger(big)
    job = _job(tmp_path, big, 2.0)
    job.write_text(job.read_text().replace("f_max = 250.0", "f_max = 320.0"))
    with pytest.raises(GridError, match=r"its lines 0-300 Hz do not cover the job's band 2-320 Hz"):
        _run(job, ("inputs",))
