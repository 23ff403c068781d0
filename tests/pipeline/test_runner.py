"""The job's stages and their typed results, without rendering a report.

The sample job's summary is compared with a stored copy made before the
pipeline was split into stages (tests/data/sample_summary_reference.json);
the correlation, load-path and sweep results are checked on small systems
against closed-form truths.
"""
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from job_stub import TWO_DOF, JobStub, two_dof_setup

from hybridfbsm import FRF
from hybridfbsm.coupling import Assembly, Connector, Substructure
from hybridfbsm.dofs import Dof
from hybridfbsm.pipeline.result import JobResult, Setup
from hybridfbsm.pipeline.runner import STAGES
from hybridfbsm.pipeline.stages.inputs import sha256
from hybridfbsm.pipeline.stages.load_paths import load_paths
from hybridfbsm.pipeline.stages.sweeps import SweepStudy, SweepTrack, sweep_study

ROOT = Path(__file__).resolve().parents[2]
JOB = ROOT / "sample_data" / "shaft_hull_job.toml"
REFERENCE = ROOT / "tests" / "data" / "sample_summary_reference.json"


def _compare(got, ref, where="summary"):
    """Every number equal to 1e-7 (relative), every string, key and length equal.

    1e-7, not tighter: the BLAS thread count changes the order of sums, and the modal figures
    (MPD, pole vectors) move by about 1e-9 between one and several threads.
    """
    if isinstance(ref, dict):
        assert isinstance(got, dict) and sorted(got) == sorted(ref), f"{where}: keys {sorted(got)} != {sorted(ref)}"
        for k in ref:
            _compare(got[k], ref[k], f"{where}/{k}")
    elif isinstance(ref, list):
        assert isinstance(got, list) and len(got) == len(ref), f"{where}: length {len(got)} != {len(ref)}"
        for i, (g, r) in enumerate(zip(got, ref, strict=True)):
            _compare(g, r, f"{where}[{i}]")
    elif isinstance(ref, float) or (isinstance(ref, int) and isinstance(got, float)):
        assert math.isclose(got, ref, rel_tol=1e-7, abs_tol=0.0), f"{where}: {got!r} != {ref!r}"
    else:
        assert got == ref, f"{where}: {got!r} != {ref!r}"


@pytest.fixture(scope="module")
def sample_run():
    from hybridfbsm.pipeline.runner import run

    return run(JOB)


def test_sample_job_summary_equals_the_stored_copy(sample_run):
    from hybridfbsm.report import _strict

    res = sample_run
    got = json.loads(json.dumps(_strict(res.summary()), default=lambda o: o.item()))
    ref = json.loads(REFERENCE.read_text())
    assert Path(got.pop("job")).name == Path(ref.pop("job")).name  # the folder of the checkout differs
    assert got.pop("job_sha256") == sha256(JOB)  # not stored: the sample job's comments may change
    _compare(got, ref)
    assert set(res.timings) == {s.field for s in STAGES}


def test_compare_catches_a_changed_number():
    ref = {"a": [1.0, {"b": 2.0}]}
    _compare({"a": [1.0 + 1e-10, {"b": 2.0}]}, ref)
    with pytest.raises(AssertionError, match=r"summary/a\[1\]/b"):
        _compare({"a": [1.0, {"b": 2.0 + 1e-6}]}, ref)


# ----------------------------------------------------------------------------- correlation
_Job = JobStub


def test_sample_job_pairs_every_identified_test_mode_close_pairs_included(sample_run):
    """Independent truth: the assembly truth's modes (assembly_truth.json, never seen by the estimator).

    Every identified test mode lies within 0.2 % of a true mode the test excites
    (``test_visible_modes_hz``) and pairs with an identified predicted mode; the
    bending-plane pairs (24.3, 48.6, 56.4 Hz), one mode in the test and two in
    the prediction, pair by subspace angle.
    """
    truth = json.loads((ROOT / "sample_data" / "assembly_truth.json").read_text())
    visible = np.array(truth["test_visible_modes_hz"])
    cor, modes = sample_run.correlation, sample_run.modes
    f_t = modes.test.frequency_hz
    assert modes.test.n_modes >= 10
    nearest = np.abs(visible[None, :] - f_t[:, None]).min(axis=1)
    assert np.all(nearest <= 2e-3 * f_t), dict(zip(modes.test_tags, np.round(nearest, 3), strict=True))
    table = cor.to_frame()
    unpaired = sorted(set(modes.test_tags) - set(table["tag"]))
    assert not unpaired, dict(zip(unpaired, [f_t[modes.test_tags.index(t)] for t in unpaired], strict=True))
    assert table["subspace_mac"].min() >= 0.9 and table["error_percent"].abs().max() <= 2.5
    f_p = modes.predicted.frequency_hz
    for f in (24.33, 48.6, 56.4):
        row = table.loc[(table["test_freq_hz"] - f).abs().idxmin()]
        partners = np.abs(f_p - row["model_freq_hz"]) <= 0.01 * row["model_freq_hz"]
        assert partners.sum() >= 2, f"the prediction does not separate the pair near {f} Hz"
        assert row["subspace_mac"] >= 0.95
    assert sample_run.summary()["n_paired"] == modes.test.n_modes >= 12


def test_sample_job_every_frf_peak_has_an_identified_mode_on_both_sides(sample_run):
    """No visible mode dropped: each CMIF peak of the test and of the prediction lies within two half-power
    half-widths of an identified mode of its side. On the sample the test's peak at 207.2 Hz (the truth's pair
    206.90 / 207.69 Hz, assembly_truth.json) had none: the selection dropped it as weak over the whole matrix;
    it is now kept (a peak estimate) and pairs with the predicted 207.8 Hz mode."""
    from hybridfbsm.modal_id.revisit import missing_peaks

    for est, peaks in ((sample_run.modes.test, sample_run.peaks.test),
                       (sample_run.modes.predicted, sample_run.peaks.predicted)):
        assert missing_peaks(est.frequency_hz, peaks.frequency_hz, peaks.damping) == []
    truth = np.array(json.loads((ROOT / "sample_data" / "assembly_truth.json").read_text())["test_visible_modes_hz"])
    added = sample_run.modes.test.extra["revisited"]
    assert [round(r["peak_hz"]) for r in added] == [207]
    assert np.abs(truth - added[0]["frequency_hz"]).min() <= 2e-3 * added[0]["frequency_hz"]
    table = sample_run.correlation.to_frame()
    row = table.loc[(table["test_freq_hz"] - 207.17).abs().idxmin()]
    assert abs(row["test_freq_hz"] - 207.17) < 0.01 and row["mac"] > 0.95


# ----------------------------------------------------------------------------- load paths
def _two_masses(freq, m_hull, m_shaft, K):
    w2 = (2 * np.pi * freq) ** 2

    def free_mass(m, dofs):  # receptance of a free point mass, -1 / (w^2 m)
        return FRF(freq, -np.eye(len(dofs))[None] / (w2[:, None, None] * m), dofs, dofs)

    n = K.shape[0]
    hull, shaft = [f"1:+{d}" for d in "XY"[:n]], [f"2:+{d}" for d in "XY"[:n]]
    subs = [Substructure("hull", free_mass(m_hull, hull)), Substructure("shaft", free_mass(m_shaft, shaft))]
    con = Connector("b", [f"hull/{d}" for d in hull], [f"shaft/{d}" for d in shaft], stiffness=K)
    return subs, con


def test_load_paths_of_two_masses_against_the_closed_form():
    """Free masses joined by a spring: the spring carries F m_h / (m_h + m_s - m_h m_s w^2 / k) ... per unit F."""
    freq = np.linspace(5.0, 60.0, 12)
    m_h, m_s = 40.0, 10.0
    K = np.diag([3e5, 2e5])
    subs, con = _two_masses(freq, m_h, m_s, K)
    st = Setup(Assembly(subs, [con]), [con], None, [], [Dof.parse("shaft/2:+X"), Dof.parse("shaft/2:+Y")],
               {"b": ["X", "Y"]})
    res = JobResult(_Job({"test": {"frf": "test.uff", "input_names": {"2:+X": "axial", "2:+Y": "lateral"}}}))
    res.setup, res.inputs = st, SimpleNamespace(freq=freq)
    lp = load_paths(res)
    w2 = (2 * np.pi * freq) ** 2
    for j, k in enumerate(np.diag(K)):
        # force in the spring per unit force on the shaft mass: k m_h / (k (m_h + m_s) - w^2 m_h m_s)
        expect = k * m_h / (k * (m_h + m_s) - w2 * m_h * m_s)
        np.testing.assert_allclose(np.abs(lp.forces[f"b:{'XY'[j]}"][:, j]), np.abs(expect), rtol=1e-8)
        np.testing.assert_allclose(np.abs(lp.forces[f"b:{'XY'[1 - j]}"][:, j]), 0.0, atol=1e-12)
    assert lp.inputs == ["axial", "lateral"]
    assert lp.dominant() == {"axial": "b:X", "lateral": "b:Y"}
    table = lp.to_frame()
    assert table.groupby("excitation")["share"].sum().tolist() == pytest.approx([1.0, 1.0])


# ----------------------------------------------------------------------------- sweeps
def test_sweep_tracks_follow_the_closed_form_frequencies():
    """Grounded hull oscillator + free shaft mass joined by a swept spring k: peaks at the 2-DOF eigenvalues."""
    st, d_in = two_dof_setup(np.linspace(2.0, 60.0, 1200))
    m1, k1, m2 = TWO_DOF["m1"], TWO_DOF["k1"], TWO_DOF["m2"]
    job = _Job({"sweep": [{"name": "s", "bearing": "b", "directions": ["X"], "range": [1e5, 1e6], "n": 10,
                           "also": [], "input": "axial", "outputs": ["hull/1:+X", "shaft/2:+X"]}]})
    sw = sweep_study(st, job, 0, {"axial": d_in})
    assert isinstance(sw, SweepStudy) and len(sw.values) == 10
    for v, peaks in zip(sw.values, sw.peaks, strict=True):
        M, Kt = np.diag([m1, m2]), np.array([[k1 + v, -v], [-v, v]])
        f_exact = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, Kt)).real)) / (2 * np.pi)
        f_exact = f_exact[f_exact > 2.0]
        np.testing.assert_allclose(np.sort(peaks), f_exact, rtol=5e-3)
    assert len(sw.tracks) == 2 and all(t.coverage() == 1.0 for t in sw.tracks)
    assert sw.tracks[0].shift_percent > 0 and sw.tracks[1].shift_percent > 0  # stiffer spring, higher modes


def test_sweep_study_table_keeps_followed_tracks_and_decade_columns():
    vals = np.array([1e6, 3e6, 1e7, 3e7, 1e8])
    tracks = [SweepTrack(np.array([20.0, 21.0, 22.0, np.nan, 24.0])),  # 4 of 5 values: kept
              SweepTrack(np.array([np.nan, np.nan, 40.0, 41.0, np.nan])),  # 2 of 5: dropped
              SweepTrack(np.array([10.0, 10.0, 10.5, 11.0, 12.0]))]
    sw = SweepStudy("s", "b", ["X"], "axial", vals, [], tracks, None, {})
    table = sw.to_frame()
    assert table["track_start_hz"].tolist() == [10.0, 20.0]
    assert table["shift_percent"].tolist() == pytest.approx([20.0, 20.0])
    assert [c for c in table.columns if c.startswith("f_at_")] == ["f_at_1e+06", "f_at_1e+07", "f_at_1e+08"]
    assert table["f_at_1e+07"].tolist() == [10.5, 22.0]
