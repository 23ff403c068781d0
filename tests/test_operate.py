"""Operating response across speeds (stage ``operate``), excitation and [operation] parsing (docs/operating.md).

Independent truths: the monolithic FE model of hull + shaft + bearings
(``sample_data/make_sample_data.py``) solved here under the same loads; the
closed-form unbalance force m e Omega^2; the same evaluation speed by speed
against one coupling for all speeds; a Dask run against the local one.
"""
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from job_stub import sample_generator

from hybridfbsm import hull
from hybridfbsm.coupling import Connector, Substructure
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import ConfigError
from hybridfbsm.excitation import parse_excitations
from hybridfbsm.operation import parse_operation
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages import operate
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.setup import setup

ROOT = Path(__file__).resolve().parents[1]
JOB = ROOT / "sample_data" / "shaft_hull_job.toml"
SEATS = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}
AXES = ("X", "Y", "Z", "RX", "RY", "RZ")
R = np.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]])  # hull = R @ shaft
EXCITATION = [
    {"name": "blade rate", "kind": "orders", "orders": [5, 10], "amplitude_N": {"X": [40.0, 8.0], "Y": [15.0, 3.0]},
     "amplitude_Nm": {"RX": [2.0, 0.5]}, "phase_deg": {"Y": [90.0, 30.0]}, "law": "speed2", "reference_rpm": 200.0},
    {"name": "unbalance", "kind": "unbalance", "mass_kg": 0.02, "eccentricity_m": 0.25},
]


@pytest.fixture(scope="module")
def gen():
    return sample_generator()


@pytest.fixture(scope="module")
def sample():
    job = load_job(JOB)
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    return res


class _Fixed:
    """The same shaft model and connectors at every speed, coupled speed by speed (no ``key``)."""

    def __init__(self, model, cons):
        self.model, self.cons = model, cons

    def __call__(self, rpm, freq):
        return self.model, self.cons


class _Grouped(_Fixed):
    """The same, coupled once for all speeds (``key`` None)."""

    def key(self, rpm):
        return None


# ----------------------------------------------------------------------------- monolithic at speed
def test_three_orders_over_20_speeds_equal_the_monolithic_forced_response(gen, sample):
    inp = sample.inputs
    H = hull.build(ROOT / "sample_data" / "hull_standin.toml")
    shaft = inp.shaft_model
    hull_sub = Substructure.from_matrices("hull", H.M.toarray(), H.K.toarray(), H.dofs, C=gen.modal_C(H),
                                          frame=inp.hull_frame)
    cons = [Connector.from_bearing(inp.bearings[b], inp.bearings[b].dofs_at(n, "hull")) for b, n in SEATS.items()]
    exc = parse_excitations(EXCITATION, "test.toml")
    exc_dofs, index = operate.excitation_dofs(shaft, exc)
    outs = [Dof.parse(x) for x in ("shaft/1:+X", "shaft/1:+Y", "shaft/11:+Y", "hull/93:+X", "hull/91:+Y",
                                   "hull/92:+Z")]
    om = operate.OperatingModel(hull_sub, _Fixed(shaft, cons), operate.shaft_labels(cons, exc_dofs, outs),
                                exc_dofs, outs, tuple(exc), (0.5, 250.0), index)
    speeds = np.linspace(60.0, 200.0, 20)
    got = operate.evaluate_speeds(om, speeds, chunk=7)
    assert list(om.orders) == [1.0, 5.0, 10.0] and np.isfinite(got["freq"]).all()

    mono, _ = gen.monolithic(H, shaft, factors=dict.fromkeys(SEATS, 1.0))
    M, K, C = mono.M.toarray(), mono.K.toarray(), mono.C.toarray()
    R6 = sla.block_diag(R, R)
    def row(d):  # the monolithic DOF of a global label
        if d.group == "shaft":
            return mono.dofs.locate([Dof(d.node, d.axis, 1, "shaft")])[0][0]
        a = int(np.argmax(R6[:, d.axis]))  # global axis -> hull axis
        return mono.dofs.locate([Dof(d.node, a, 1, "hull")])[0][0]
    i_exc = [row(d) for d in exc_dofs]
    for k, rpm in enumerate(speeds):
        w_rot = 2 * np.pi * rpm / 60
        for o, order in enumerate(om.orders):
            w = order * w_rot
            p = np.zeros(mono.n_dof, complex)
            g = (rpm / 200.0) ** 2
            if order == 1:                                   # m e Omega^2 rotating with the shaft
                p[i_exc[index[("unbalance", "Y")]]] += 0.005 * w_rot ** 2
                p[i_exc[index[("unbalance", "Z")]]] += -1j * 0.005 * w_rot ** 2
            else:
                j = [5.0, 10.0].index(order)
                ph = {"X": 0.0, "Y": [90.0, 30.0][j], "RX": 0.0}
                for c, amp in (("X", [40.0, 8.0]), ("Y", [15.0, 3.0]), ("RX", [2.0, 0.5])):
                    p[i_exc[index[("blade rate", c)]]] += g * amp[j] * np.exp(1j * np.deg2rad(ph[c]))
            X = np.linalg.solve(K - w * w * M + 1j * w * C, p)
            ref = X[[row(d) for d in outs]]
            np.testing.assert_allclose(got["response"][k, o], ref, rtol=0, atol=1e-8 * np.abs(ref).max())
            P_in = 0.5 * np.real(np.sum(p * np.conj(1j * w * X)))  # 1/2 Re(F . conj(v))
            assert got["injected"][k, o] == pytest.approx(P_in, rel=1e-8)
            F, P = [], []
            for b, dname in zip(got["bearing"], got["direction"], strict=True):
                a = AXES.index(dname)
                i_s = mono.dofs.locate([Dof(inp.bearings[b].node[a].node, a, 1, "shaft")])[0][0]
                i_h = mono.dofs.locate([Dof(SEATS[b], h, 1, "hull") for h in range(6)])[0]
                u_seat = R6[:, a] @ X[i_h]
                F.append(float(np.real(inp.bearings[b].matrices()[0][a, a])) * (X[i_s] - u_seat))  # on the seat
                P.append(0.5 * np.real(F[-1] * np.conj(1j * w * u_seat)))
            F, P = np.array(F), np.array(P)
            np.testing.assert_allclose(got["force"][k, o], F, rtol=0, atol=1e-8 * np.abs(F).max())
            np.testing.assert_allclose(got["power"][k, o], P, rtol=0, atol=1e-8 * abs(P_in))


# ----------------------------------------------------------------------------- the job's engine
@pytest.fixture(scope="module")
def sample_operating(sample):
    return operate.run(sample)


def test_one_coupling_for_all_speeds_equals_coupling_speed_by_speed(sample, sample_operating):
    om = operate.build_model(sample.inputs, sample.setup, sample.job.operating)
    assert om.shaft.key(120.0) == 120.0                # the sample's shaft spins (gyroscopic terms): speed by speed
    args = (om.shaft_labels, om.inputs, om.outputs, om.excitations, om.band, om.exc_index)
    fixed = (sample.inputs.shaft_model, om.shaft.static)  # a shaft without speed terms: one coupling serves all
    grouped = operate.OperatingModel(om.hull, _Grouped(*fixed), *args)
    slow = operate.OperatingModel(om.hull, _Fixed(*fixed), *args)
    speeds = np.array(sample.job.operating.operation.speeds_rpm[::3])
    a, b = grouped.evaluate(speeds), slow.evaluate(speeds)
    for key in ("response", "force", "power", "injected"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=1e-12 * np.nanmax(np.abs(b[key])), equal_nan=True)


class _OneByOne:
    """The job's shaft, coupled speed by speed (no ``fixed_connectors``: one Assembly per speed)."""

    def __init__(self, shaft):
        self.shaft = shaft

    def __call__(self, rpm, freq):
        return self.shaft(rpm, freq)


def test_spinning_shaft_all_speeds_coupled_in_one_call_equal_speed_by_speed(sample):
    """The job's path for a spinning shaft with fixed connectors (every speed's shaft FRFs stacked, one
    coupling) against one coupling per speed; 60 and 120 rpm share a line (10x and 5x at 10 Hz), coupled
    in a second layer."""
    om = operate.build_model(sample.inputs, sample.setup, sample.job.operating)
    assert om.shaft.fixed_connectors and om.shaft.key(120.0) == 120.0
    speeds = np.array(sample.job.operating.operation.speeds_rpm)[[0, 9, 30, 46, 70]]   # 60, 78, 120, 152, 200
    lines = np.array([om.lines(x) for x in speeds])
    assert lines[0, 2] == lines[2, 1] == 10.0                # one frequency, two speeds: two shaft FRFs
    slow = operate.OperatingModel(om.hull, _OneByOne(om.shaft), om.shaft_labels, om.inputs, om.outputs,
                                  om.excitations, om.band, om.exc_index)
    a, b = om.evaluate(speeds), slow.evaluate(speeds)
    for key in ("response", "force", "power", "injected"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=1e-12 * np.nanmax(np.abs(b[key])), equal_nan=True)


def test_unbalance_force_is_m_e_omega_squared_at_order_1():
    (e,) = parse_excitations([EXCITATION[1]], "job.toml")
    h = e.harmonics(150.0)
    w = 2 * np.pi * 150 / 60
    assert list(h) == [1.0] and h[1.0]["Y"] == pytest.approx(0.005 * w * w) and h[1.0]["Z"] == pytest.approx(
        -0.005j * w * w)


def test_speed_laws():
    e = parse_excitations([dict(EXCITATION[0], law="table", table_rpm=[0, 100, 300], table_factor=[0, 1.0, 2.0],
                                reference_rpm=None)], "job.toml")[0]
    assert e.factor(200.0) == pytest.approx(1.5)
    s2 = parse_excitations([EXCITATION[0]], "job.toml")[0]
    assert s2.harmonics(100.0)[5.0]["X"] == pytest.approx(40.0 / 4)
    assert s2.harmonics(200.0)[10.0]["Y"] == pytest.approx(3.0 * np.exp(1j * np.pi / 6))


def test_sample_summary_and_tables(sample_operating):
    op = sample_operating
    s = op.summary()["operating"]
    assert s["orders"] == [1.0, 5.0, 10.0] and s["n_speeds"] == 71 and "1e-06 m/s^2" in s["level"]
    assert any("outside the band" in n for n in s["notes"])           # 1x below 2 Hz at the low speeds
    t = op.track_frame()
    assert list(t.columns)[:4] == ["speed_rpm", "order", "frequency_hz", "output"]
    lev = t.columns[-1]
    assert lev == "level_dB_re_1e-06_m_per_s2"
    k, o, j = 10, 1, 3
    row = t[(t["speed_rpm"] == op.speeds_rpm[k]) & (t["order"] == op.orders[o]) & (t["output"] == op.outputs[j])]
    w = 2 * np.pi * op.freq[k, o]
    assert row[lev].iloc[0] == pytest.approx(20 * np.log10(w * w * abs(op.response[k, o, j]) / np.sqrt(2) / 1e-6))
    r = op.ranking_frame()
    first = r[(r["speed_rpm"] == op.speeds_rpm[k]) & (r["order"] == 5.0)]
    assert list(first["rank"]) == [1, 2, 3] and first["power_W"].is_monotonic_decreasing
    assert first["share"].sum() == pytest.approx(1.0)


def test_sample_per_output_contributions_sum_to_the_response(sample_operating):
    op = sample_operating
    hj = [j for j, o in enumerate(op.outputs) if o.startswith("hull/")]
    ref = op.response[:, :, hj]
    ok = np.isfinite(ref)
    assert ok.sum() > 1000
    np.testing.assert_allclose(op.contribution[:, :, hj].sum(axis=3)[ok], ref[ok], rtol=0,
                               atol=1e-10 * np.abs(ref[ok]).max())


def test_dask_engine_equals_the_local_one(sample):
    distributed = pytest.importorskip("dask.distributed")
    om = operate.build_model(sample.inputs, sample.setup, sample.job.operating)
    speeds = np.array(sample.job.operating.operation.speeds_rpm[:30])
    local = operate.evaluate_speeds(om, speeds, chunk=8)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        remote = operate.evaluate_speeds(om, speeds, chunk=8, scheduler=client)
    for key in ("freq", "response", "force", "power", "injected"):
        np.testing.assert_array_equal(remote[key], local[key])


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("edit, match", [
    (lambda t: t.update(amplitude_N={"W": [1.0, 1.0]}), r"#1 \('blade rate'\): amplitude_N: unknown component 'W'"),
    (lambda t: t.update(amplitude_N={"RX": [1.0, 1.0]}), r"unknown component 'RX'; RX goes in amplitude_Nm"),
    (lambda t: t.update(orders=[5, 0]), r"orders = \[5, 0\]: every order must be > 0"),
    (lambda t: t.update(orders=[-1, 5]), r"every order must be > 0 \(got -1\)"),
    (lambda t: t.update(law="cubic"), r"law = 'cubic'"),
    (lambda t: t.pop("reference_rpm"), r"reference_rpm = None"),
    (lambda t: t.update(amplitude_N={"X": [1.0]}), r"amplitude_N.X = \[1.0\]: expected 2 amplitudes"),
    (lambda t: t.update(kind="random"), r"kind = 'random'"),
    (lambda t: t.update(colour="red"), r"unknown keys \['colour'\]"),
])
def test_excitation_errors_are_one_line_naming_the_table_and_key(edit, match):
    t = {k: (dict(v) if isinstance(v, dict) else v) for k, v in EXCITATION[0].items()}
    edit(t)
    with pytest.raises(ConfigError, match=match) as err:
        parse_excitations([t], "job.toml")
    assert "\n" not in str(err.value) and str(err.value).startswith("job.toml: [[excitation]] #1")


def test_broadband_spectrum_csv_units_and_band(tmp_path):
    good = tmp_path / "spec.csv"
    good.write_text("frequency_hz,Y_N2/Hz,RX_Nm2/Hz\n5,1e-2,1e-4\n10,2e-2,1e-4\n")
    (e,) = parse_excitations([{"name": "tip", "kind": "broadband", "file": "spec.csv"}], tmp_path / "job.toml",
                             (2.0, 250.0))
    assert e.psd and e.components == ("Y", "RX") and e.spectrum["Y"][1] == 2e-2
    cases = {"frequency_hz,Y_N2/Hz\n1,1\n300,1\n": r"spec.csv: the spectrum 1-300 Hz lies outside the job's band 2-250",
             "frequency_hz,Y_lbf\n5,1\n": r"spec.csv: column 'Y_lbf': unit 'lbf'",
             "frequency_hz,Q_N\n5,1\n": r"spec.csv: column 'Q_N': unknown component 'Q'",
             "frequency_hz,RX_N\n5,1\n": r"unknown component 'RX' for unit N",
             "frequency_hz,Y_N,Z_N2/Hz\n5,1,1\n": r"mixes amplitude and PSD",
             "freq,Y_N\n5,1\n": r"expected frequency_hz"}
    for text, match in cases.items():
        good.write_text(text)
        with pytest.raises(ConfigError, match=match) as err:
            parse_excitations([{"name": "tip", "kind": "broadband", "file": "spec.csv"}], tmp_path / "job.toml",
                              (2.0, 250.0))
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("table, match", [
    ({"speed_rpm": [200, 60]}, r"speed_rpm = \[200, 60\]: the range must increase"),
    ({"speed_rpm": [-10, 60]}, r"speed -10 rpm is negative"),
    ({"speeds_rpm": [60, 50]}, r"the speeds must increase"),
    ({"speed_rpm": [60, 200], "speeds_rpm": [60]}, r"not both"),
    ({}, r"one of them"),
    ({"speed_rpm": [60, 200], "n_speeds": 1}, r"n_speeds = 1: a range \[LO, HI\] needs at least 2 speeds; for one "
                                               r"speed give speeds_rpm = \[60\]"),
    ({"speed_rpm": [100, 100]}, r"LO = HI; for one speed give speeds_rpm = \[100\]"),
    ({"speeds_rpm": [100, 100]}, r"speed 100 rpm is given twice"),
    ({"speeds_rpm": []}, r"expected a list of one or more speeds"),
    ({"speed_rpm": [60, 200], "loud": 1}, r"unknown keys \['loud'\]"),
])
def test_operation_errors(table, match):
    with pytest.raises(ConfigError, match="job.toml: \\[operation\\]: .*" + match):
        parse_operation(table, "job.toml")


@pytest.mark.parametrize("table, match", [
    ({"level": "loud"}, r"level = 'loud'"),
    ({"outputs": "hull/1:+X"}, r"outputs = 'hull/1:\+X': expected an array"),
    ({"chunk": 0}, r"chunk = 0"),
])
def test_response_key_errors(table, match):
    with pytest.raises(ConfigError, match="job.toml: \\[operation\\]: " + match):
        operate.parse_response(table, "job.toml")


def test_operation_speeds():
    assert parse_operation({"speed_rpm": [60, 200], "n_speeds": 8}, "j").speeds_rpm == tuple(np.linspace(60, 200, 8))
    assert parse_operation({"speeds_rpm": [10, 20.5]}, "j").speeds_rpm == (10.0, 20.5)
    one = parse_operation({"speeds_rpm": [120.0]}, "j")
    assert one.speeds_rpm == (120.0,) and one.service_rpm == (120.0, 120.0)


def test_one_service_speed_equals_the_sweep_at_that_speed(sample, sample_operating, tmp_path):
    """``speeds_rpm = [120.0]``: the stage runs, its numbers are the 71-speed sweep's at 120 rpm, figures draw."""
    import dataclasses

    from hybridfbsm.pipeline.stages.operate import OperatingSettings

    st = sample.job.operating
    one = OperatingSettings(dataclasses.replace(st.operation, speeds_rpm=(120.0,), service_rpm=(120.0, 120.0)),
                            st.excitations, st.response)
    om = operate.build_model(sample.inputs, sample.setup, one)
    op = operate.passivity_check(operate.result_from(om, [120.0], operate.evaluate_speeds(om, [120.0]),
                                                     "acceleration"), sample.setup)
    k = list(sample_operating.speeds_rpm).index(120.0)
    ref = sample_operating
    np.testing.assert_allclose(op.response[0], ref.response[k], rtol=1e-12, atol=0)
    np.testing.assert_allclose(op.power[0], ref.power[k], rtol=1e-10, atol=1e-14 * np.nanmax(np.abs(ref.power[k])))
    np.testing.assert_array_equal(op.nonpassive[0], ref.nonpassive[k])
    s = op.summary()["operating"]
    assert s["n_speeds"] == 1 and s["speeds_rpm"] == [120.0, 120.0]
    fig = operate.plot_order_tracks(op.speeds_rpm, op.orders, op.levels(), op.outputs, ylabel="dB")
    assert all(len(line.get_xdata()) == 1 and line.get_marker() == "o" for ax in fig.axes for line in ax.lines)
    fig = operate.plot_path_power(op.speeds_rpm, op.orders, op.bearing_power(), op.bearings)
    assert len(fig.axes[1].patches) == len(op.bearings)
    op.write_h5(tmp_path / "operating.h5")
    assert len(op.track_frame()) == len(op.orders) * len(op.outputs)


# ----------------------------------------------------------------------------- entrained water
def test_propeller_added_mass_adds_exactly_the_stated_mass_and_inertia_at_the_hub():
    from hybridfbsm import shaftline

    cfg = shaftline.load_config(ROOT / "sample_data" / "propeller_shaft.toml")
    dry = shaftline.build(cfg, bearings="free")
    wet_cfg = dict(cfg, propeller=dict(cfg["propeller"], added_mass={"axial": 0.5, "lateral": 0.2, "polar": 0.25,
                                                                       "diametral": 0.1}))
    wet = shaftline.build(wet_cfg, bearings="free")
    hub = dry.named_nodes["propeller"]
    idx, _ = dry.dofs.locate([Dof(hub, a, 1, "shaft") for a in range(6)])
    dM = (wet.M - dry.M).toarray()
    whole = {"m": 37.8, "Jx": 0.257, "Jd": (0.152 + 0.143) / 2}          # Table 3 of the config, whole propeller
    expect = np.diag([0.5 * whole["m"], 0.2 * whole["m"], 0.2 * whole["m"], 0.25 * whole["Jx"], 0.1 * whole["Jd"],
                      0.1 * whole["Jd"]])
    np.testing.assert_allclose(dM[np.ix_(idx, idx)], expect, rtol=1e-12, atol=1e-12)
    dM[np.ix_(idx, idx)] = 0
    assert np.abs(dM).max() == 0
    # the free shaft's rigid axial mass grows by the axial added mass (closed form: 1^T M 1 along X)
    ex = np.array([1.0 if d.axis == 0 else 0.0 for d in dry.dofs])
    assert ex @ wet.M @ ex - ex @ dry.M @ ex == pytest.approx(0.5 * 37.8, rel=1e-12)
    vals = dict(cfg, propeller=dict(cfg["propeller"], added_mass={"axial_kg": 10.0, "polar_kg_m2": 0.05}))
    dv = (shaftline.build(vals, bearings="free").M - dry.M).toarray()[np.ix_(idx, idx)]
    np.testing.assert_allclose(np.diag(dv), [10.0, 0, 0, 0.05, 0, 0], atol=1e-12)


@pytest.mark.parametrize("table, match", [
    ({"axial": -0.1}, r"key 'propeller.added_mass.axial': must be a number >= 0"),
    ({"axial": 0.5, "polar_kg_m2": 0.1}, r"key .propeller.added_mass.: give factors or values, not both"),
    ({"radial": 0.5}, r"key .propeller.added_mass.: unknown keys \[.radial.\]"),
])
def test_propeller_added_mass_errors(table, match):
    from hybridfbsm import shaftline

    cfg = shaftline.load_config(ROOT / "sample_data" / "propeller_shaft.toml")
    bad = dict(cfg, propeller=dict(cfg["propeller"], added_mass=table))
    with pytest.raises(ConfigError, match=r"propeller_shaft.toml: " + match):
        shaftline.build(bad, bearings="free")


# ----------------------------------------------------------------------------- broadband, job read, CLI
def test_broadband_amplitude_spectrum_equals_the_harmonic_of_the_same_amplitude(sample, tmp_path):
    """A one-line amplitude spectrum at the 5th order's frequency gives |u|^2 of that harmonic."""
    from hybridfbsm.pipeline.stages.operate import OperatingSettings

    rpm = 120.0
    (tmp_path / "spec.csv").write_text("frequency_hz,X_N,Y_N\n10.0,40.0,15.0\n")
    exc = parse_excitations([{"name": "h", "kind": "orders", "orders": [5], "amplitude_N": {"X": [40.0]}},
                             {"name": "b", "kind": "broadband", "file": "spec.csv"}], tmp_path / "job.toml",
                            (2.0, 250.0))
    settings = OperatingSettings(parse_operation({"speeds_rpm": [rpm, 2 * rpm]}, "job.toml"), tuple(exc))
    om = operate.build_model(sample.inputs, sample.setup, settings)
    got = om.evaluate([rpm, 2 * rpm])
    only_x = np.abs(got["response"][0, 0]) ** 2                    # the harmonic X = 40 N at 10 Hz
    cf = om.couple(rpm, np.array([10.0]))
    y = np.abs(15.0 * cf.response[0, :, om.exc_index[("b", "Y")]]) ** 2
    np.testing.assert_allclose(got["broadband"][0, 0], only_x + y, rtol=1e-12)


def test_a_bad_excitation_is_found_when_the_job_is_read(tmp_path):
    text = JOB.read_text().replace('amplitude_N = { X = [40.0, 8.0]', 'amplitude_N = { W = [40.0, 8.0]')
    job = tmp_path / "job.toml"
    job.write_text(text)
    with pytest.raises(ConfigError, match=r"job.toml: \[\[excitation\]\] #1 \('blade rate'\): amplitude_N: "
                                          r"unknown component 'W'"):
        load_job(job)


def test_excitation_errors_name_the_table_as_number_and_name(sample, tmp_path):
    """One form, ``[[excitation]] #k (name)``, from the job check at read and from the stage."""
    text = JOB.read_text()
    assert "mass_kg = 0.02" in text
    job = tmp_path / "job.toml"
    job.write_text(text.replace("mass_kg = 0.02", "mass = 0.02"))
    with pytest.raises(ConfigError, match=r"job.toml: \[\[excitation\]\] #2 \('unbalance'\): unknown keys "
                                          r"\['mass'\]"):
        load_job(job)
    exc = parse_excitations([EXCITATION[1], dict(EXCITATION[0], at="nowhere")], "job.toml")
    with pytest.raises(ConfigError, match=r"job.toml: \[\[excitation\]\] #2 \('blade rate'\): at = 'nowhere': "
                                          r"no shaft DOF nowhere:\+X"):
        operate.excitation_dofs(sample.inputs.shaft_model, exc, "job.toml")


def test_an_unknown_hull_output_names_the_key_the_label_as_written_and_some_that_exist(sample):
    import dataclasses

    st = sample.job.operating
    bad = dataclasses.replace(st, response=dataclasses.replace(st.response, outputs=("hull/9999:+Z",)))
    with pytest.raises(ConfigError, match=r"shaft_hull_job.toml: \[operation\] outputs: 'hull/9999:\+Z' is not a DOF "
                                          r"of the hull's FRFs .*available: hull/91:\+Y, .*\(40 in all") as err:
        operate.build_model(sample.inputs, sample.setup, bad)
    assert "9999:+Y" not in str(err.value)        # the hull frame's label is not shown
    good = dataclasses.replace(st, response=dataclasses.replace(st.response, outputs=("hull/1005:+Z",)))
    assert "hull/1005:+Z" in [d.full_label for d in operate.build_model(sample.inputs, sample.setup, good).outputs]


def test_cli_operate_prints_the_peaks(capsys):
    import json

    from hybridfbsm import cli

    assert cli.main(["operate", str(JOB), "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["level"].startswith("acceleration dB re 1e-06")
    peak = max((p for p in out["peaks"] if p["order"] == 10.0 and p["output"].startswith("hull/")),
               key=lambda p: p["peak_level_dB"])
    assert 140 <= peak["speed_rpm"] <= 185 and peak["dominant_power_path"] in SEATS
    once = [p for p in out["peaks"] if p["order"] == 1.0]       # every order-1 line non-passive: no path named
    assert once and all(p["dominant_power_path"] is None for p in once)
    assert cli.main(["operate", str(ROOT / "sample_data" / "shaft_hull_job_mc.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs [operation]" in err[0]


def test_bearings_tabulated_against_speed_are_taken_at_each_speed(tmp_path):
    """A journal table at the stern bearing: each speed is coupled with the bearing at that speed (one by one)."""
    import re

    from hybridfbsm import shaftline
    from hybridfbsm.pipeline.stages.bearings import _bearing_connector

    sample = ROOT / "sample_data"
    (tmp_path / "journal.csv").write_text("speed_rpm,k_yy,k_yz,k_zy,k_zz,c_yy,c_yz,c_zy,c_zz\n"
                                          "0,0.6e7,1.0e6,-1.5e6,0.7e7,2.0e3,1.0e2,1.0e2,2.0e3\n"
                                          "300,1.6e7,4.0e6,-5.0e6,1.8e7,4.0e3,3.0e2,3.0e2,5.0e3\n")
    shaft = (sample / "propeller_shaft.toml").read_text()
    shaft = shaft.replace('stiffness = { y = 1.1e7, z = 1.1e7 }  # lateral only\ndamping = { y = 0.0, z = 0.0 }',
                          'table = "journal.csv"')
    (tmp_path / "propeller_shaft.toml").write_text(shaft)
    job = JOB.read_text().replace('config = "propeller_shaft.toml"',
                                  f'config = "{tmp_path / "propeller_shaft.toml"}"\nspeed_rpm = 150.0')
    for name in ("hull_measured.uff", "assembly_test.uff", "assembly_modal.uff", "hull_measured.h5"):
        job = job.replace(f'"{name}"', f'"{sample / name}"')
    job = re.sub(r"n_speeds = \d+.*", "n_speeds = 4", job)
    (tmp_path / "job.toml").write_text(job)
    j = load_job(tmp_path / "job.toml")
    res = JobResult(j)
    res.inputs = read_inputs(j)
    res.setup = setup(res.inputs)
    om = operate.build_model(res.inputs, res.setup, j.operating)
    assert om.shaft.key(100.0) == 100.0                            # speed by speed
    got = om.evaluate(np.array(j.operating.operation.speeds_rpm))
    cfg = res.inputs.shaft_cfg
    n_dof = {p.node: p.n_dof for p in res.inputs.points}
    for k, rpm in enumerate(j.operating.operation.speeds_rpm):
        specs = {b.name: b for b in shaftline.connectors(cfg, speed_rpm=rpm)}
        f = om.lines(rpm)
        cons = [_bearing_connector(specs[c["bearing"]], int(c["hull_node"]), f[np.isfinite(f)], False,
                                   n_dof.get(int(c["hull_node"])))[0] for c in j.table("connection")]
        spinning = operate.shaft_at_speed(res.inputs, rpm)[0]          # built anew at this speed
        one = operate.OperatingModel(om.hull, _Fixed(spinning, cons), om.shaft_labels, om.inputs,
                                     om.outputs, om.excitations, om.band, om.exc_index).evaluate([rpm])
        for key in ("response", "power"):  # the job's shaft comes from two builds (shaftline.speed.ShaftAtSpeed)
            np.testing.assert_allclose(got[key][k], one[key][0], rtol=1e-9, atol=1e-12 * np.nanmax(np.abs(one[key][0])),
                                       equal_nan=True)
    lo, hi = (operate.OperatingModel(om.hull, _Fixed(res.inputs.shaft_model, om.shaft.static), om.shaft_labels,
                                     om.inputs, om.outputs, om.excitations, om.band, om.exc_index)
              .evaluate(np.array(j.operating.operation.speeds_rpm))["response"], got["response"])
    assert np.nanmax(np.abs(lo - hi)) > 1e-3 * np.nanmax(np.abs(hi))   # the bearing's speed does matter
