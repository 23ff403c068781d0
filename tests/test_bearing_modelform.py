"""Model-form term of the bearing-identification intervals: a stated shaft-model tolerance (bearing_id.modelform).

Cases of our own: the synthetic chain assembly of tests/test_bearing_id.py, whose "test" is the coupled model
with altered bearings (truth factors 0.67-1.3 on the nominal) and a shaft that differs from the model's by about
1 % in frequency: its stiffness 2 % higher or lower (frequencies x 1.00995 or x 0.98995), or the mass of one shaft
node 4 % lower (the shaft's elastic mode +0.92 %, a shift that is not a uniform scaling). The identification uses
the model's shaft. Without the term (shaft_tolerance = 0) the intervals come from the residuals alone, and in the
last case two of the four exclude the truth; with the stated 1 % tolerance every interval holds it.
"""
import numpy as np
import pytest
from test_bearing_id import INS, OUTS, TRUE_E1, TRUE_E2, TRUE_K1, TRUE_K2, _chain, _params, _test_frf

from hybridfbsm.bearing_id import IdentifySpec, identify_bearings
from hybridfbsm.bearing_id.modelform import scaled_shaft_assembly
from hybridfbsm.bearing_id.spec import SETTINGS
from hybridfbsm.coupling import Assembly, Connector
from hybridfbsm.frf import FRF

TRUE = {("b1", "X"): TRUE_K1[0], ("b1", "Y"): TRUE_K1[1], ("b2", "X"): TRUE_K2[0], ("b2", "Y"): TRUE_K2[1]}


def _assembly(k1=(2e5, 3e5, 4e5), k2=(5e5, 6e5), eta1=(0.0, 0.0, 0.0), eta2=(0.0, 0.0), shaft_k=1.0,
              shaft_m=(10.0, 8.0)):
    hull = _chain("hull", [1, 2], [40.0, 30.0], [4e5, 2e5], 3e5)
    shaft = _chain("shaft", [10, 11], list(shaft_m), [0.0, 0.0], 8e5 * shaft_k)
    b1 = Connector("b1", ["hull/1:+X", "hull/1:+Y", "hull/1:+Z"], ["shaft/10:+X", "shaft/10:+Y", "shaft/10:+Z"],
                   stiffness=np.array(k1) * (1 + 1j * np.array(eta1)))
    b2 = Connector("b2", ["hull/2:+X", "hull/2:+Y"], ["shaft/11:+X", "shaft/11:+Y"],
                   stiffness=np.array(k2) * (1 + 1j * np.array(eta2)))
    return Assembly([hull, shaft], [b1, b2])


def _identify(truth, tolerance):
    spec = IdentifySpec(_params(), dict(SETTINGS, min_coherence=0.0, max_pair_misfit=1e9, shaft_tolerance=tolerance))
    model = _assembly()
    return identify_bearings(model, OUTS, INS, _test_frf(truth), spec, kind="receptance",
                             shaft_scaled=lambda c: _assembly(shaft_k=c * c))


CASES = {"stiffer shaft": dict(shaft_k=1.02), "softer shaft": dict(shaft_k=0.98),
         "lighter shaft node": dict(shaft_m=(9.6, 8.0))}


@pytest.mark.parametrize("case", CASES)
def test_every_interval_holds_the_truth_with_the_stated_shaft_tolerance(case):
    res = _identify(_assembly(TRUE_K1, TRUE_K2, TRUE_E1, TRUE_E2, **CASES[case]), 0.01)
    got = {(e.bearing, e.direction): e for e in res.estimates if e.identifiable}
    assert set(got) == set(TRUE)
    for key, k in TRUE.items():
        e = got[key]
        assert abs(e.value / k - 1) < 0.03, (key, e.value / k)  # the shaft error biases the estimate ~1-2.5 %
        assert e.ci95_low <= k <= e.ci95_high, (key, e.ci95_low / k, e.ci95_high / k)
        assert e.sd_log["model_form"] > 0.005
    assert "shaft model's stated frequency tolerance (1 %" in res.summary()["identify"]["ci95"]


def test_without_the_term_the_residuals_alone_miss_the_truth():
    res = _identify(_assembly(TRUE_K1, TRUE_K2, TRUE_E1, TRUE_E2, **CASES["lighter shaft node"]), 0.0)
    missed = [(e.bearing, e.direction) for e in res.estimates
              if e.identifiable and not e.ci95_low <= TRUE[(e.bearing, e.direction)] <= e.ci95_high]
    assert missed == [("b2", "X"), ("b2", "Y")]
    assert all(e.sd_log["model_form"] == 0.0 for e in res.estimates if e.identifiable)


def test_the_lighter_node_moves_the_shaft_mode_by_about_one_percent():
    def elastic_hz(m1, m2, k=8e5):  # two masses on a spring: sqrt(k (1/m1 + 1/m2)) / 2 pi
        return np.sqrt(k * (1 / m1 + 1 / m2)) / (2 * np.pi)

    assert elastic_hz(9.6, 8.0) / elastic_hz(10.0, 8.0) - 1 == pytest.approx(0.0092, abs=5e-4)


def test_scaled_shaft_is_the_receptance_of_the_scaled_stiffness():
    """A one-DOF shaft 1 / (k (1 + i eta) - w^2 m): Y(f / c) / c^2 is exactly 1 / (c^2 k (1 + i eta) - w^2 m)."""
    from hybridfbsm.coupling import Substructure

    m, k, eta, c = 12.0, 3e5, 0.02, 1.013
    freq = np.linspace(2.0, 120.0, 60)

    def shaft(f, stiffness=k):
        w2 = (2 * np.pi * np.asarray(f)) ** 2
        return FRF(f, (1 / (stiffness * (1 + 1j * eta) - w2 * m))[:, None, None], ["10:+X"], ["10:+X"], "receptance")

    hull = FRF(freq, (1 / (5e5 - (2 * np.pi * freq) ** 2 * 40.0))[:, None, None], ["1:+X"], ["1:+X"], "receptance")
    base = Assembly([Substructure("hull", hull), Substructure("shaft", shaft(freq))],
                    [Connector("b", ["hull/1:+X"], ["shaft/10:+X"], stiffness=[2e5])])
    got = scaled_shaft_assembly(base, shaft)(c)
    assert got.subs["hull"] is base.subs["hull"]
    np.testing.assert_allclose(got.subs["shaft"]._source.frf.data, shaft(freq, c * c * k).data, rtol=1e-12)
