"""One ``Assembly.couple`` per distinct coupling request of the sample job (issue 20).

A request is a (substructures, connectors, frequency grid) set; several
output/input sets on one system and grid are one request (one call with
``input_sets``, then selections). The operate stage's spinning shaft is a
system of its own per speed; it couples all speeds of a chunk of speeds in one
stacked call, one more per layer of lines that two speeds share
(``OperatingModel.couple_stacked``): its count is derived below from the job's
speeds, orders, band and chunk size.
"""
import pickle
import traceback
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm.coupling import Assembly, coupled_example
from hybridfbsm.coupling import assembly as assembly_module
from hybridfbsm.pipeline import runner
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.stages import uncertainty as stage_uncertainty

ROOT = Path(__file__).resolve().parents[2]
JOB = ROOT / "sample_data" / "shaft_hull_job.toml"


def _system(asm: Assembly, freq) -> tuple:
    """What makes a request distinct: the substructures, the connectors (impedance at the ends) and the grid."""
    f = asm._grid(freq, False)[0]
    cons = tuple((c.name, tuple(np.round(c.impedance(f[[0, -1]], False).ravel(), 6).tolist()))
                 for c in asm.connectors)
    subs = tuple((n, len(s.outputs), len(s.inputs)) for n, s in asm.subs.items())
    return subs, cons, len(f), round(float(f[0]), 9), round(float(f[-1]), 9)


def _stage_of(stack) -> str:
    files = [f.filename for f in stack if "/pipeline/stages/" in f.filename]
    return Path(files[-1]).stem if files else "other"


@pytest.fixture(scope="module")
def counted():
    """The sample job run in this process (the uncertainty stage too: no pool), every couple and sweep recorded."""
    calls, sweeps = [], []
    orig_couple, orig_sweep = Assembly.couple, Assembly.sweep

    def couple(self, outputs, inputs, *args, **kw):
        freq = kw.get("freq", args[1] if len(args) > 1 else None)
        calls.append((_stage_of(traceback.extract_stack()), _system(self, freq)))
        return orig_couple(self, outputs, inputs, *args, **kw)

    def sweep(self, *args, **kw):
        sweeps.append(_stage_of(traceback.extract_stack()))
        return orig_sweep(self, *args, **kw)

    mp = pytest.MonkeyPatch()
    mp.setattr(assembly_module.Assembly, "couple", couple)
    mp.setattr(assembly_module.Assembly, "sweep", sweep)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = runner.run(JOB)
    finally:
        mp.undo()
    return res, calls, sweeps


def test_one_couple_per_distinct_request(counted):
    res, calls, _ = counted
    job = load_job(JOB)
    others = [(stage, key) for stage, key in calls if stage != "operate"]
    # the job's requests outside operate: prediction, modes, load paths, power, export and the uncertainty
    # nominal all ask the setup's assembly on the job's grid; campbell would couple its spinning shaft
    expected = {_system(res.setup.assembly, None)}
    if job.spec.get("operation") is not None and job.table("operation").get("diagram", True) is not False:
        expected |= {key for stage, key in others if stage == "campbell"}
    assert {key for _, key in others} == expected
    assert len(others) == len(expected), [stage for stage, _ in others]
    assert [stage for stage, _ in others] == ["predict"]


def test_sweeps_couple_nothing_more(counted):
    _, calls, sweeps = counted
    assert not [c for c in calls if c[0] == "sweeps"]
    assert sweeps == ["sweeps"] * len(load_job(JOB).table("sweep"))


def test_uncertainty_worker_couples_nothing(counted):
    """The pool's first-order part (run here, as in the worker) takes the prediction as its nominal."""
    res, _, _ = counted
    payload = pickle.dumps((res.job, res.version, res.inputs, res.setup, res.prediction))
    n = []
    orig = Assembly.couple

    def couple(self, *a, **kw):
        n.append(1)
        return orig(self, *a, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(assembly_module.Assembly, "couple", couple)
        out, _ = stage_uncertainty._worker(payload)
    assert n == []
    np.testing.assert_allclose(out.frf.value, res.prediction.frf.data, rtol=1e-12, atol=0)


def test_uncertainty_forces_are_the_load_paths(counted):
    """One row naming and one function: the uncertainty's nominal forces are the load paths' forces."""
    res, _, _ = counted
    f = res.uncertainty.forces
    assert f.outputs == list(res.load_paths.forces)
    for r, row in enumerate(f.outputs):
        np.testing.assert_allclose(f.value[:, r, :], res.load_paths.forces[row], rtol=1e-12,
                                   atol=1e-12 * np.abs(f.value).max())


def test_input_sets_equal_separate_couplings():
    """Each input set of one call equals a coupling of that set alone, to the last bit."""
    asm = coupled_example()
    f = np.linspace(1.0, 30.0, 40)
    outs = ["hull/1:+X", "shaft/2:+X"]
    one = asm.couple(outs, ["shaft/2:+X"], freq=f, input_sets=[["hull/1:+X", "shaft/2:+X"], ["hull/1:+X"]])
    alone = [asm.couple(outs, ins, freq=f) for ins in (["shaft/2:+X"], ["hull/1:+X", "shaft/2:+X"], ["hull/1:+X"])]
    for got, ref in zip((one.frf, *one.sets), alone, strict=True):
        assert np.array_equal(got.data, ref.data)
    np.testing.assert_array_equal(one.cond, alone[0].cond)
    sel = one.select(["shaft/2:+X"], ["hull/1:+X"])
    assert np.array_equal(sel.data[:, 0, 0], alone[2].data[:, 1, 0])


def test_sweep_condition_equals_a_fresh_coupling():
    """The sweep's condition numbers at chosen values equal those of a new Assembly with that stiffness."""
    asm = coupled_example()
    f = np.linspace(1.0, 30.0, 40)
    values = [1e2, 1e4, 1e7]
    sw = asm.sweep("bearing", "stiffness", values, ["shaft/2:+X"], ["shaft/2:+X"], freq=f, condition_at=[0, 2],
                   cond_warn=10.0)
    for j in (0, 2):
        con = replace(asm.connectors[0], stiffness=values[j])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ref = Assembly(list(asm.subs.values()), [con]).couple(["shaft/2:+X"], ["shaft/2:+X"], freq=f,
                                                                  cond_warn=10.0)
        np.testing.assert_allclose(sw.condition[j], ref.cond, rtol=1e-12)
        assert sw.condition_warnings[j] == [str(w.message) for w in caught]
    assert 1 not in sw.condition


def _lines(fig):
    return [np.asarray(ln.get_ydata(), float) for ax in fig.axes for ln in ax.get_lines()]


def test_each_figure_built_in_one_place(counted):
    """The report's sweep, load-path and band figures are drawn by the function the result's plot() uses."""
    from hybridfbsm.pipeline.stages.load_paths import plot_bearing_forces
    from hybridfbsm.pipeline.stages.sweeps import plot_sweep
    from hybridfbsm.pipeline.stages.uncertainty import plot_band
    from hybridfbsm.report.document import Report
    from hybridfbsm.report.sections.load_paths import _bearing_section
    from hybridfbsm.report.sections.sweeps import _sweep_section
    from hybridfbsm.report.sections.uncertainty import _uncertainty_section

    res, _, _ = counted
    rep = Report("t")
    for section in (_sweep_section, _bearing_section, _uncertainty_section):
        section(rep, res)
    figs = rep._figures
    draw, args, kw = figs["sweep_1_thrust_bearing"]
    assert draw is plot_sweep
    for got, ref in zip(_lines(draw(*args, **kw)), _lines(res.sweeps[0].plot()), strict=True):
        np.testing.assert_array_equal(got, ref)
    name = res.load_paths.inputs[0]
    draw, args, kw = figs[f"bearing_forces_{name}"]
    assert draw is plot_bearing_forces
    for got, ref in zip(_lines(draw(*args, **kw)), _lines(res.load_paths.plot(0)), strict=True):
        np.testing.assert_array_equal(got, ref)
    band = [v for k, v in figs.items() if k.startswith("band_")]
    assert band and all(draw is plot_band for draw, _, _ in band)
    draw, args, kw = band[0]
    o, i = next((o, i) for o in range(len(res.uncertainty.frf.outputs)) for i in range(2)
                if np.array_equal(args[1], res.uncertainty.band.value[:, o, i]))
    for got, ref in zip(_lines(draw(*args, **kw)), _lines(res.uncertainty.plot(o, i, res.inputs.test_frf)),
                        strict=True):
        np.testing.assert_array_equal(got, ref)


def test_operate_couples_once_per_chunk_and_layer_of_shared_lines(counted):
    res, calls, _ = counted
    s = load_job(JOB).settings
    speeds = np.asarray(s.operation.speeds_rpm, float)
    orders = sorted({o for e in s.excitation for o in e.orders if e.kind != "broadband"})
    lo, hi = s.band.f_min, s.band.f_max
    expected = 0
    for a in range(0, len(speeds), s.response.chunk):
        f = np.array([o * r / 60.0 for r in speeds[a:a + s.response.chunk] for o in orders])
        f = np.round(f[(f >= lo - 1e-9) & (f <= hi + 1e-9)], 12)
        expected += int(np.unique(f, return_counts=True)[1].max())   # layers: the most speeds sharing a line
    got = [stage for stage, _ in calls if stage == "operate"]
    assert len(got) == expected, (len(got), expected)
    assert expected < len(speeds)                                    # not one coupling per speed
