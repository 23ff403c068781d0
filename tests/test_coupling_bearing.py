"""Typed bearings: BearingSpec -> Connector.from_bearing against monolithic FE models.

The truth is the joined system assembled with ``hybridfbsm.fe`` directly:
the bearing is one spring element between the shaft node (rigid offset to
the spring point) and the hull node at the spring point, full complex 6x6
stiffness and viscous 6x6 damping. The coupled FRFs of the two separate
FE models, joined through ``Connector.from_bearing``, must equal its
inverse on every line to 1e-9 (max |Y_fbs - Y_mono| / max |Y_mono| per line).
"""
import fe_helpers as fe
import numpy as np
import pytest

from hybridfbsm import shaftline
from hybridfbsm.coupling import Assembly, BearingSpec, Connector, Substructure
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import ConfigError
from hybridfbsm.fe import ModelBuilder, circular_section

FREQ = np.linspace(3.0, 400.0, 120)
OFFSET = np.array([0.0, 0.07, -0.03])          # spring point minus shaft node (m)
OUTPUTS = ["shaft/1:+Y", "shaft/1:+X", "shaft/5:+RZ", "shaft/9:+Z", "hull/103:+Y", "hull/102:+RX"]
INPUTS = ["shaft/1:+Y", "shaft/9:+X", "hull/103:+Z"]


def stern_matrices():
    """A full 6x6 with tilt stiffness and cross terms (symmetric real part, lossy), and a full damping."""
    K = np.diag([2.0e7, 1.1e7, 1.3e7, 4.0e5, 3.0e5, 2.5e5])
    K[1, 2] = K[2, 1] = 3.0e6
    K[1, 5] = K[5, 1] = 4.0e5
    K[0, 4] = K[4, 0] = -2.0e5
    C = np.diag([300.0, 200.0, 250.0, 5.0, 4.0, 4.0])
    C[1, 2] = C[2, 1] = 40.0
    return K * (1 + 0.03j), C


def shaft_builder(b: ModelBuilder):
    sec = circular_section(0.1, 2.1e11, 7850.0, 0.3)
    for i, x in enumerate(np.linspace(0.0, 2.0, 9)):
        b.add_node(i + 1, (x, 0.0, 0.0))
    for i in range(8):
        b.add_beam(i + 1, i + 2, sec)


def hull_builder(b: ModelBuilder):
    """A clamped-clamped beam whose node 102 sits at the stern spring point, node 104 below node 7."""
    sec = circular_section(0.25, 2.1e11, 7850.0, 0.3, d_in=0.2)
    xs = [0.0, 0.5, 1.0, 1.5, 2.0]
    for i, x in enumerate(xs):
        b.add_node(101 + i, np.array([x, 0.0, 0.0]) + OFFSET)
    for i in range(4):
        b.add_beam(101 + i, 102 + i, sec, ref=(0.0, 0.0, 1.0))
    b.fix(101)
    b.fix(105)


def specs(stiffness=None):
    K, C = stern_matrices()
    node3 = tuple(Dof(3, a, 1, "shaft") for a in range(6))
    node7 = tuple(Dof(7, a, 1, "shaft") for a in range(6))
    stern = BearingSpec("stern", node3, np.array([0.5, 0, 0]) + OFFSET, OFFSET, K if stiffness is None else stiffness,
                        C, ("X", "Y", "Z", "RX", "RY", "RZ"))
    Ki = np.diag([5e7, 8.2e6, 8.2e6, 0, 0, 0]).astype(complex)
    inter = BearingSpec("intermediate", node7, (1.5, 0, 0), (0, 0, 0), Ki, np.diag([500.0, 80, 80, 0, 0, 0]),
                        ("X", "Y", "Z"))
    return stern, inter


def monolithic(K_stern):
    b = ModelBuilder()
    shaft_builder(b)
    hull_builder(b)
    stern, inter = specs()
    b.add_spring(3, 102, K_stern, stern.damping, offset_a=OFFSET)
    b.add_spring(7, 104, inter.stiffness, inter.damping)
    return b.build()


def truth(model, freq):
    """Monolithic FRF at OUTPUTS x INPUTS (node ids are unique across the two parts)."""
    strip = [lab.split("/")[1] for lab in OUTPUTS], [lab.split("/")[1] for lab in INPUTS]
    return model.frf(freq, *strip, method="direct").data


def substructures():
    out = []
    for name, build in (("shaft", shaft_builder), ("hull", hull_builder)):
        b = ModelBuilder()
        build(b)
        m = b.build(group=name)
        out.append(Substructure.from_matrices(name, m.M.toarray(), m.K.toarray(), m.dofs))
    return out


def test_offset_full_matrix_bearing_equals_monolithic():
    stern, inter = specs()
    cons = [Connector.from_bearing(stern, stern.dofs_at(102, "hull")),
            Connector.from_bearing(inter, inter.dofs_at(104, "hull"))]
    assert cons[0].transform_b is not None and not cons[0].is_diagonal
    assert cons[1].transform_b is None and cons[1].is_diagonal  # on its node, diagonal: the plain form
    got = Assembly(substructures(), cons).couple(OUTPUTS, INPUTS, freq=FREQ).data
    err = fe.rel_err_per_line(got, truth(monolithic(stern.stiffness), FREQ))
    assert err.max() < 1e-9, err.max()


def test_dropping_the_offset_or_the_cross_terms_is_visible():
    """The check above can fail: without the offset (or with the diagonal only) the answer moves by far more."""
    stern, inter = specs()
    want = truth(monolithic(stern.stiffness), FREQ)
    for wrong in (BearingSpec("stern", stern.node, (0.5, 0, 0), (0, 0, 0), stern.stiffness,
                              stern.damping, stern.directions),
                  BearingSpec("stern", stern.node, stern.position, stern.offset,
                              np.diag(np.diag(stern.stiffness)), stern.damping, stern.directions)):
        cons = [Connector.from_bearing(wrong, wrong.dofs_at(102, "hull")),
                Connector.from_bearing(inter, inter.dofs_at(104, "hull"))]
        got = Assembly(substructures(), cons).couple(OUTPUTS, INPUTS, freq=FREQ).data
        assert fe.rel_err_per_line(got, want).max() > 1e-2


def test_frequency_dependent_bearing_per_line():
    """A callable stiffness K(f) equals, line by line, the monolithic model built with K at that line."""
    K0, _ = stern_matrices()
    f = FREQ[::30]

    def K_of(freq):
        return K0[None] * (1 + 2e-3 * np.asarray(freq))[:, None, None]

    stern, inter = specs(stiffness=K_of)
    cons = [Connector.from_bearing(stern, stern.dofs_at(102, "hull"), freq=f),
            Connector.from_bearing(inter, inter.dofs_at(104, "hull"))]
    got = Assembly(substructures(), cons).couple(OUTPUTS, INPUTS, freq=f).data
    for j, fj in enumerate(f):
        want = truth(monolithic(K_of([fj])[0]), np.array([fj]))
        assert fe.rel_err_per_line(got[j:j + 1], want).max() < 1e-9
    with pytest.raises(Exception, match="give freq"):
        Connector.from_bearing(stern, stern.dofs_at(102, "hull"))


def test_from_bearing_checks_the_hull_dofs():
    stern, _ = specs()
    with pytest.raises(ConfigError, match="6 directions"):
        Connector.from_bearing(stern, ["hull/102:+X"])
    with pytest.raises(ConfigError, match="does not match direction"):
        Connector.from_bearing(stern, [Dof(102, a, 1, "hull") for a in (1, 0, 2, 3, 4, 5)])


def test_shaftline_bearings_reach_the_grounded_model_through_a_rigid_hull():
    """shaftline.connectors (offset spring point, full matrix) coupled to a near-rigid hull = the grounded build."""
    cfg = shaftline.small_shaft_example(offset=0.07, cross=2e6)
    free = shaftline.build(cfg, bearings="free")
    grounded = shaftline.build(cfg, bearings="grounded")
    specs_ = shaftline.connectors(cfg)
    assert [s.name for s in specs_] == ["stern_bearing", "intermediate_bearing"]
    assert np.allclose(specs_[0].offset, [0, 0.07, 0]) and specs_[0].stiffness[1, 2] == 2e6
    hull_nodes = [1001, 1002]
    hull_dofs = [Dof(n, a, 1, "hull") for n in hull_nodes for a in range(6)]
    hull = Substructure.from_matrices("hull", 1e3 * np.eye(12), 1e20 * np.eye(12), hull_dofs)
    cons = [Connector.from_bearing(s, s.dofs_at(n, "hull")) for s, n in zip(specs_, hull_nodes, strict=True)]
    shaft_dofs = sorted({d for c in cons for d in c.dofs_b} | {Dof(1, 1, 1, "shaft"), Dof(9, 0, 1, "shaft")},
                        key=lambda d: (d.node, d.axis))
    shaft = Substructure("shaft", free.frf(FREQ, [d.label for d in shaft_dofs], [d.label for d in shaft_dofs]))
    outs = ["shaft/1:+Y", "shaft/9:+X", "shaft/3:+RX"]
    got = Assembly([hull, shaft], cons).couple(outs, ["shaft/1:+Y", "shaft/9:+X"]).data
    want = grounded.frf(FREQ, ["1:+Y", "9:+X", "3:+RX"], ["1:+Y", "9:+X"]).data
    assert fe.rel_err_per_line(got, want).max() < 1e-7
