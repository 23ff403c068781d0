"""Connector rows reached through a rigid offset (a transform): one mapping of rows everywhere.

A bearing whose spring point is off its node joins k directions at the
spring point to more than k shaft DOFs (``u_P = u_N + theta_N x offset``).
Every consumer of connector rows must go through :meth:`Connector.terms`:
the report's connector table, the load paths and the uncertainty's forces
and linearised variance. Truths: the load-path forces of the coupling
(``stages.bearing_forces``, formed from the coupled responses through
``terms``), and a brute-force finite-difference Jacobian of those forces.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from uncertainty_case import model  # noqa: E402

from hybridfbsm import uncertainty as unc  # noqa: E402
from hybridfbsm.coupling import Assembly, Connector  # noqa: E402
from hybridfbsm.pipeline.result import Setup  # noqa: E402
from hybridfbsm.pipeline.stages.load_paths import bearing_forces  # noqa: E402

INS = ("shaft/12:+X", "hull/9:+Z")
FREQ = np.linspace(5, 150, 5)


def _offset_model(freq):
    """The synthetic case with its bearing's two rows reached through transforms on both sides.

    Side a: rows X, Y of hull node 9 plus 0.2 of its Z in row Y (3 DOFs, 2 rows);
    side b: shaft node 11 X, Y with 0.3 of node 12 X in row Y and -0.1 of node 12 Z in row X.
    """
    m = model(freq)
    Ta = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.2]])
    Tb = np.array([[1.0, 0.0, 0.0, -0.1], [0.0, 1.0, 0.3, 0.0]])
    con = Connector("bearing", ["hull/9:+X", "hull/9:+Y", "hull/9:+Z"],
                    ["shaft/11:+X", "shaft/11:+Y", "shaft/12:+X", "shaft/12:+Z"],
                    stiffness=np.array([[3e5, 2e4], [2e4, 5e5]]), damping=np.diag([50.0, 60.0]),
                    transform_a=Ta, transform_b=Tb)
    return unc.HybridModel(m.measured, "hull", m.points, m.others, [con], m.frame)


def test_offset_rows_have_one_name_and_one_label_per_row():
    con = _offset_model(FREQ).connectors[0]
    assert con.size == 2 and con.row_directions() == ["0", "1"]  # both sides transformed: rows by number
    assert con.row_labels("a") == ["hull/9:+X", "hull/9:+Y + 0.2 hull/9:+Z"]
    assert con.row_labels("b") == ["shaft/11:+X - 0.1 shaft/12:+Z", "shaft/11:+Y + 0.3 shaft/12:+X"]
    plain = Connector("c", ["hull/9:+X", "hull/9:+Y"], ["shaft/11:+X", "shaft/11:+Y", "shaft/11:+Z"],
                      stiffness=1e5, transform_b=np.array([[1.0, 0, 0.05], [0, 1.0, 0]]))
    assert plain.row_directions() == ["X", "Y"]
    assert plain.row_labels("b") == ["shaft/11:+X + 0.05 shaft/11:+Z", "shaft/11:+Y"]
    neg = Connector("n", ["hull/9:+X"], ["shaft/11:+X", "shaft/11:+Y"], stiffness=1e5,
                    transform_b=np.array([[-1.0, -0.5]]))
    assert neg.row_labels("b") == ["-shaft/11:+X - 0.5 shaft/11:+Y"]


def test_uncertainty_forces_through_offsets_equal_the_load_path_forces():
    m = _offset_model(FREQ)
    names, forces = unc.connector_forces(m, INS)
    asm = m.assembly()
    st = Setup(asm, list(m.connectors), None, [], [], {"bearing": ["0", "1"]})
    ref = bearing_forces(st, list(INS))
    assert names == ["bearing:0", "bearing:1"]
    for r, key in enumerate(["bearing:0", "bearing:1"]):
        assert np.allclose(forces[:, r], ref[key], rtol=1e-10, atol=0)


def _fd_variance(m, v, fn):
    H = m.measured.data
    base = fn(None)
    out = np.zeros(base.shape)
    for p in range(H.shape[1]):
        for q in range(H.shape[2]):
            h = 1e-7 * np.abs(H[:, p, q])
            d = np.zeros_like(H)
            d[:, p, q] = h
            J = (fn(m.with_data(H + d)) - base) / h[:, None, None]
            out += np.abs(J) ** 2 * v[:, p, q][:, None, None]
    return out


def test_linear_variance_through_offsets_matches_finite_difference_jacobian():
    m = _offset_model(FREQ)
    v = np.random.default_rng(3).uniform(0.5, 1.5, m.measured.shape) * np.abs(m.measured.data) ** 2 * 1e-4
    outs = ("hull/4:+X", "shaft/12:+Z")
    lin = unc.linear_variance(m, v, outs, INS, kind="receptance")
    ref = _fd_variance(m, v, lambda meas: m.couple(list(outs), list(INS), "receptance", meas).data)
    assert np.allclose(lin.variance, ref, rtol=1e-4)
    fl = unc.linear_force_variance(m, v, INS)
    ref = _fd_variance(m, v, lambda meas: unc.connector_forces(m, INS, meas)[1])
    assert np.allclose(fl.variance, ref, rtol=1e-3)


def test_report_connector_table_lists_offset_rows():
    m = _offset_model(FREQ)
    hull, shaft = m.assembly().subs["hull"], m.assembly().subs["shaft"]
    con = m.connectors[0]
    st = Setup(Assembly([hull, shaft], [con]), [con], None, [], [], {"bearing": ["0", "1"]})
    df = st.connector_frame(10.0)
    assert list(df["shaft DOF"]) == con.row_labels("b") and list(df["stiffness_N_per_m"]) == [3e5, 5e5]
