"""Object-layer coupling against the monolithic FE model of the joined system.

A shaft (3-D Euler-Bernoulli beam, 8 elements) sits in a free-free beam that
stands in for the hull (10 elements), carried by a stern, an intermediate
and a thrust bearing. Every case is checked on every frequency line:
max |Y_fbs - Y_mono| / max |Y_mono| < 1e-9, where Y_mono inverts the
assembled K - w^2 M + j w C of the joined model.
"""
import pathlib
import re
from functools import lru_cache

import fe_helpers as fe
import numpy as np
import pytest

from hybridfbsm.coupling import Assembly, Connector, SingularInterfaceError, Substructure, decouple
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import ConfigError, DofMismatchError, GridError, IllConditionedWarning, KindError
from hybridfbsm.frf import FRF, G0
from hybridfbsm.interface import Frame
from hybridfbsm.modal import modes_from_matrices

FREQ = np.linspace(2.0, 300.0, 150)
TOL = 1e-9
AX = "XYZ"
# (name, shaft node, hull node, axes, stiffness N/m, damping N s/m)
BEARINGS = [("stern", 103, 6, (1, 2), (1.1e7, 1.1e7), 20.0),
            ("intermediate", 106, 7, (1, 2), (8.2e6, 8.2e6), 20.0),
            ("thrust", 109, 8, (0, 1, 2), (1.2e8, 2.5e7, 2.5e7), 50.0)]
OUTPUTS = ["hull/3:+Z", "hull/11:+Y", "hull/8:RZ", "shaft/101:+Y", "shaft/105:-Z", "shaft/109:+X"]
INPUTS = ["shaft/101:+Y", "hull/1:+X", "shaft/109:+X"]


@lru_cache(None)
def models(frame_case=False):
    """Hull and shaft; with ``frame_case`` the system lies along global z and the shaft is written in its own frame."""
    if not frame_case:
        hull = fe.beam(10, 18.0, first_node=1, group="hull", diameter=0.4, alpha=0.5, beta=1e-5)
        shaft = fe.beam(8, 4.0, first_node=101, group="shaft", origin=(10.0, 0.0, 0.5), alpha=0.5, beta=1e-5)
        return hull, shaft, shaft, None
    R = np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]])  # local x -> global z, local z -> global -x
    hull = fe.beam(10, 18.0, first_node=1, group="hull", diameter=0.4, rotation=R, alpha=0.5, beta=1e-5)
    shaft_global = fe.beam(8, 4.0, first_node=101, group="shaft", rotation=R, origin=(0.5, 0, 9.0),
                           alpha=0.5, beta=1e-5)
    shaft_local = fe.beam(8, 4.0, first_node=101, group="shaft", alpha=0.5, beta=1e-5)
    return hull, shaft_global, shaft_local, Frame.from_axes(x="+Z", y="+Y", origin=(0.5, 0, 9.0))


def connectors(kinds=None, axes_map=None, bearings=BEARINGS):
    """Connectors (kinds: name -> 'elastic' | 'rigid') and the monolithic springs / rigid pairs."""
    kinds = kinds or {}
    out = []
    for name, sn, hn, axes, ks, c in bearings:
        gaxes = [axes_map[a] if axes_map else a for a in axes]
        a = [f"hull/{hn}:+{AX[g]}" for g in gaxes]
        b = [f"shaft/{sn}:+{AX[g]}" for g in gaxes]
        if kinds.get(name) == "rigid":
            out.append(Connector(name, a, b, rigid=True))
        else:
            out.append(Connector(name, a, b, stiffness=list(ks), damping=c))
    return out


def mono(hull, shaft, kinds=None, axes_map=None, extra=(), bearings=BEARINGS):
    kinds = kinds or {}
    springs, rigid = [], []
    for name, sn, hn, axes, ks, c in bearings:
        gaxes = [axes_map[a] if axes_map else a for a in axes]
        ia = [hull.index(hn, g) for g in gaxes]
        ib = [hull.n + shaft.index(sn, g) for g in gaxes]
        if kinds.get(name) == "rigid":
            rigid.append((ia, ib))
        else:
            springs.append((ia, ib, np.diag(ks), c * np.eye(len(ks))))
    parts = [hull, shaft] + [p for p, _ in extra]
    springs += [s for _, ss in extra for s in ss]
    return fe.monolithic(parts, springs, rigid)[0]


def index_of(label, parts):
    d = Dof.parse(label)
    off = 0
    for p in parts:
        if p.dofs[0].group == d.group:
            return off + p.index(d.node, d.axis), d.sign
        off += p.n
    raise KeyError(label)


def truth(rec, parts, outputs=OUTPUTS, inputs=INPUTS, freq=FREQ):
    r = [index_of(x, parts) for x in outputs]
    c = [index_of(x, parts) for x in inputs]
    Y = rec(freq, [i for i, _ in r], [i for i, _ in c])
    return Y * np.outer([s for _, s in r], [s for _, s in c])[None]


def subs(hull, shaft, frame=None):
    return [Substructure.from_matrices("hull", hull.M, hull.K, hull.dofs, hull.C),
            Substructure.from_matrices("shaft", shaft.M, shaft.K, shaft.dofs, shaft.C, frame=frame)]


def check(res, want):
    err = fe.rel_err_per_line(res.data, want)
    assert err.max() < TOL, f"max relative difference {err.max():.3g}"
    return err.max()


@pytest.mark.parametrize("case", ["elastic", "rigid", "mixed"])
def test_two_fe_models_equal_monolithic(case):
    hull, shaft, _, _ = models()
    kinds = {"elastic": {}, "rigid": {n: "rigid" for n, *_ in BEARINGS},
             "mixed": {"thrust": "rigid", "stern": "elastic"}}[case]
    asm = Assembly(subs(hull, shaft), connectors(kinds))
    res = asm.couple(OUTPUTS, INPUTS, freq=FREQ)
    check(res, truth(mono(hull, shaft, kinds), [hull, shaft]))
    assert np.all(np.isfinite(res.cond)) and res.cond.shape == FREQ.shape


def test_frame_transform_equals_monolithic():
    """Shaft written with x as its axis; in the global frame its x is the hull's z (z -> -x)."""
    hull, shaft_g, shaft_l, frame = models(frame_case=True)
    amap = {0: 2, 1: 1, 2: 0}  # bearing axes (shaft-local) -> global axes
    kinds = {"thrust": "rigid"}
    asm = Assembly(subs(hull, shaft_l, frame), connectors(kinds, amap))
    outs = ["hull/3:+Z", "hull/11:+Y", "hull/8:RX", "shaft/101:+Y", "shaft/105:-X", "shaft/109:+Z", "shaft/104:RY"]
    ins = ["shaft/101:+X", "hull/1:+Z", "shaft/109:-Z"]
    res = asm.couple(outs, ins, freq=FREQ)
    check(res, truth(mono(hull, shaft_g, kinds, amap), [hull, shaft_g], outs, ins))


def test_mirrored_frame_equals_monolithic():
    """The round shaft is symmetric about its local x-y plane, so a frame that mirrors local z describes the
    same physical shaft as the proper rotation; rotations (pseudovectors) must come out the same."""
    hull, shaft_g, shaft_l, frame = models(frame_case=True)
    mirror = Frame.from_axes(x="+Z", y="+Y", z="+X", origin=frame.origin)
    assert mirror.handedness == -1.0
    amap = {0: 2, 1: 1, 2: 0}
    kinds = {"thrust": "rigid"}
    asm = Assembly(subs(hull, shaft_l, mirror), connectors(kinds, amap))
    outs = ["hull/3:+Z", "hull/8:RX", "shaft/101:+Y", "shaft/105:-X", "shaft/104:RY", "shaft/106:RX",
            "shaft/109:RZ"]
    ins = ["shaft/101:+X", "shaft/105:RY", "shaft/107:-RZ"]
    res = asm.couple(outs, ins, freq=FREQ)
    check(res, truth(mono(hull, shaft_g, kinds, amap), [hull, shaft_g], outs, ins))


def test_single_line_and_one_chunk():
    hull, shaft, _, _ = models()
    asm = Assembly(subs(hull, shaft), connectors({"thrust": "rigid"}))
    want = truth(mono(hull, shaft, {"thrust": "rigid"}), [hull, shaft], freq=FREQ[7:8])
    for memory_mb in (None, 1e-6):
        check(asm.couple(OUTPUTS, INPUTS, freq=FREQ[7:8], memory_mb=memory_mb), want)
    with pytest.raises(ValueError, match="memory_mb"):
        asm.couple(OUTPUTS, INPUTS, freq=FREQ[7:8], memory_mb=0)


def test_three_substructures():
    hull, shaft, _, _ = models()
    motor = fe.chain([85.0, 40.0], [3.3e6], [30.0], group="motor", first_node=201, ground={1: (5.5e6, 10.0)})
    ext = [(motor, [([hull.n + shaft.index(109, 0)], [hull.n + shaft.n + 0], 3.0e5, 5.0)])]
    rec = mono(hull, shaft, extra=ext)
    cons = connectors() + [Connector("coupling", ["shaft/109:+X"], ["motor/201:+X"], stiffness=3.0e5, damping=5.0)]
    sb = subs(hull, shaft) + [Substructure.from_matrices("motor", motor.M, motor.K, motor.dofs, motor.C)]
    outs = OUTPUTS + ["motor/202:+X"]
    ins = INPUTS + ["motor/201:+X"]
    res = Assembly(sb, cons).couple(outs, ins, freq=FREQ)
    check(res, truth(rec, [hull, shaft, motor], outs, ins))


def measured_hull(hull, freq=FREQ, extra_out=("3:+Z", "11:+Y", "8:RZ"), extra_in=("1:+X",), drop_input=None):
    """The hull as a 'measured' accelerance in g/N with unknown units, outputs != inputs."""
    iface = [f"{hn}:+{AX[a]}" for _, _, hn, axes, _, _ in BEARINGS for a in axes]
    outs = list(dict.fromkeys(iface + list(extra_out)))
    ins = [d for d in dict.fromkeys(iface + list(extra_in)) if d != drop_input]
    r = [hull.index(Dof.parse(d).node, Dof.parse(d).axis) for d in outs]
    c = [hull.index(Dof.parse(d).node, Dof.parse(d).axis) for d in ins]
    w = 2 * np.pi * freq
    acc = -(w ** 2)[:, None, None] * fe.receptance(hull, freq, r, c) / G0
    return FRF(freq, acc, outs, ins, kind="accelerance", units="unknown", source="hull_test.unv")


def test_measured_accelerance_with_model_result_in_asked_kind():
    hull, shaft, _, _ = models()
    frf = measured_hull(hull)
    with pytest.raises(KindError, match="unknown units"):
        Substructure("hull", frf)
    sb = [Substructure("hull", frf, units="g/N"),
          Substructure.from_matrices("shaft", shaft.M, shaft.K, shaft.dofs, shaft.C)]
    res = Assembly(sb, connectors()).couple(OUTPUTS, INPUTS, kind="accelerance")
    assert res.frf.kind == "accelerance"
    w = 2 * np.pi * FREQ
    check(res, -(w ** 2)[:, None, None] * truth(mono(hull, shaft), [hull, shaft]))
    mob = Assembly(sb, connectors()).couple(OUTPUTS, INPUTS, kind="mobility")
    check(mob, 1j * w[:, None, None] * truth(mono(hull, shaft), [hull, shaft]))


def test_modal_substructure():
    """The shaft from all its modes (stiffness-proportional damping maps exactly to modal damping)."""
    hull, _, _, _ = models()
    shaft = fe.beam(8, 4.0, first_node=101, group="shaft", origin=(10.0, 0.0, 0.5), beta=1e-5)
    mm = modes_from_matrices(shaft.M, shaft.K, shaft.dofs)
    mm = modes_from_matrices(shaft.M, shaft.K, shaft.dofs, damping=1e-5 * 2 * np.pi * mm.freq_hz / 2)
    sb = [Substructure.from_matrices("hull", hull.M, hull.K, hull.dofs, hull.C), Substructure.from_modal("shaft", mm)]
    res = Assembly(sb, connectors()).couple(OUTPUTS, INPUTS, freq=FREQ)
    # modes from eigh carry round-off relative to the largest eigenvalue (4e-10 here); allow for that
    err = fe.rel_err_per_line(res.data, truth(mono(hull, shaft), [hull, shaft]))
    assert err.max() < 1e-8


def test_zero_stiffness_gives_uncoupled():
    hull, shaft, _, _ = models()
    zero = [(n, s, h, a, tuple(0.0 for _ in k), 0.0) for n, s, h, a, k, c in BEARINGS]
    res = Assembly(subs(hull, shaft), connectors(bearings=zero)).couple(OUTPUTS, INPUTS, freq=FREQ)
    check(res, truth(mono(hull, shaft, bearings=zero), [hull, shaft]))
    assert np.abs(res.data[:, 0, 0]).max() == 0.0  # hull output, shaft input: no path


def test_reciprocity():
    hull, shaft, _, _ = models()
    dofs = ["hull/3:+Z", "hull/11:+Y", "shaft/101:+Y", "shaft/109:+X"]
    res = Assembly(subs(hull, shaft), connectors({"thrust": "rigid"})).couple(dofs, dofs, freq=FREQ)
    assert res.frf.reciprocity() < 1e-10


def test_stiffness_to_infinity_tends_to_rigid():
    hull, shaft, _, _ = models()
    rigid = Assembly(subs(hull, shaft), connectors({n: "rigid" for n, *_ in BEARINGS})).couple(
        OUTPUTS, INPUTS, freq=FREQ[:40]).data
    errs = []
    for k in (1e9, 1e11, 1e13):
        stiff = [(n, s, h, a, tuple(k for _ in kk), 0.0) for n, s, h, a, kk, c in BEARINGS]
        Yk = Assembly(subs(hull, shaft), connectors(bearings=stiff)).couple(OUTPUTS, INPUTS, freq=FREQ[:40]).data
        errs.append(fe.rel_err_per_line(Yk, rigid).max())
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-4


def test_memory_chunks_give_same_result():
    hull, shaft, _, _ = models()
    asm = Assembly(subs(hull, shaft), connectors())
    one = asm.couple(OUTPUTS, INPUTS, freq=FREQ, memory_mb=None).data
    many = asm.couple(OUTPUTS, INPUTS, freq=FREQ, memory_mb=0.01).data
    assert np.allclose(one, many, rtol=1e-13, atol=0)


def test_connector_forms_agree():
    """Per-direction, full matrix, frequency-dependent arrays and a measured compliance FRF."""
    hull, shaft, _, _ = models()
    w = 2 * np.pi * FREQ
    base = Assembly(subs(hull, shaft), connectors()).couple(OUTPUTS, INPUTS, freq=FREQ).data
    variants = []
    for form in ("matrix", "full", "freq", "frf"):
        cons = []
        for name, sn, hn, axes, ks, c in BEARINGS:
            a = [f"hull/{hn}:+{AX[g]}" for g in axes]
            b = [f"shaft/{sn}:+{AX[g]}" for g in axes]
            z = np.asarray(ks)[None, :] + 1j * w[:, None] * c
            if form == "matrix":
                cons.append(Connector(name, a, b, matrix=np.stack([np.diag(x) for x in z]), freq=FREQ))
            elif form == "full":
                cons.append(Connector(name, a, b, stiffness=np.diag(ks), damping=c * np.eye(len(ks))))
            elif form == "freq":
                cons.append(Connector(name, a, b, stiffness=np.broadcast_to(ks, (len(FREQ), len(ks))),
                                      damping=np.full(len(FREQ), c), freq=FREQ))
            else:
                comp = FRF(FREQ, np.stack([np.diag(1 / x) for x in z]), [f"{i}:+X" for i in range(len(ks))],
                           [f"{i}:+X" for i in range(len(ks))])
                cons.append(Connector(name, a, b, frf=comp))
        got = Assembly(subs(hull, shaft), cons).couple(OUTPUTS, INPUTS, freq=FREQ).data
        variants.append(fe.rel_err_per_line(got, base).max())
    assert max(variants) < 1e-10, variants


def test_cross_term_bearing_matrix_equals_monolithic():
    hull, shaft, _, _ = models()
    Kt = np.array([[1.2e8, 2e6, -1e6], [2e6, 2.5e7, 3e6], [-1e6, 3e6, 2.5e7]])
    Ct = np.array([[50.0, 5, 0], [5, 40, 2], [0, 2, 40]])
    bearings = BEARINGS[:2]
    cons = connectors(bearings=bearings) + [Connector("thrust", ["hull/8:+X", "hull/8:+Y", "hull/8:+Z"],
                                                      ["shaft/109:+X", "shaft/109:+Y", "shaft/109:+Z"],
                                                      stiffness=Kt, damping=Ct)]
    ia = [hull.index(8, a) for a in range(3)]
    ib = [hull.n + shaft.index(109, a) for a in range(3)]
    springs = []
    for _name, sn, hn, axes, ks, c in bearings:
        springs.append(([hull.index(hn, g) for g in axes], [hull.n + shaft.index(sn, g) for g in axes],
                        np.diag(ks), c * np.eye(len(ks))))
    rec = fe.monolithic([hull, shaft], springs + [(ia, ib, Kt, Ct)])[0]
    res = Assembly(subs(hull, shaft), cons).couple(OUTPUTS, INPUTS, freq=FREQ)
    check(res, truth(rec, [hull, shaft]))


def test_coordinates_match_labels():
    hull, shaft, _, _ = models()
    cons = []
    for name, sn, hn, axes, ks, c in BEARINGS:
        cons.append(Connector.at_points(name, a=("hull", hull.nodes[hn] + 1e-4), b=("shaft", shaft.nodes[sn]),
                                        directions=[f"+{AX[g]}" for g in axes], tol=1e-3, stiffness=list(ks),
                                        damping=c))
    got = Assembly(subs(hull, shaft), cons).couple(OUTPUTS, INPUTS, freq=FREQ).data
    want = Assembly(subs(hull, shaft), connectors()).couple(OUTPUTS, INPUTS, freq=FREQ).data
    assert np.array_equal(got, want)
    with pytest.raises(DofMismatchError, match="within"):
        Assembly(subs(hull, shaft), [Connector.at_points("x", ("hull", (5.0, 2.0, 0)), ("shaft", (10, 0, .5)),
                                                         "X", tol=1e-3)])


def test_sweep_equals_direct_coupling_and_moves_axial_mode():
    hull, shaft, _, _ = models()
    asm = Assembly(subs(hull, shaft), connectors())
    values = [1e7, 1e8, 1e9]
    sw = asm.sweep("thrust", "stiffness", values, OUTPUTS, INPUTS, freq=FREQ, directions=[0])
    for v, frf in zip(values, sw.frfs, strict=True):
        bear = [b if b[0] != "thrust" else (b[0], b[1], b[2], b[3], (v,) + b[4][1:], b[5]) for b in BEARINGS]
        direct = Assembly(subs(hull, shaft), connectors(bearings=bear)).couple(OUTPUTS, INPUTS, freq=FREQ).data
        assert fe.rel_err_per_line(frf.data, direct).max() < TOL
        assert fe.rel_err_per_line(frf.data, truth(mono(hull, shaft, bearings=bear), [hull, shaft])).max() < TOL
    assert len(sw.frfs) == 3 and sw.values == values
    # scale and damping sweeps, several connectors at once
    sc = asm.sweep(["stern", "intermediate"], "scale", [0.5, 2.0], OUTPUTS, INPUTS, freq=FREQ)
    bear = [b if b[0] == "thrust" else (b[0], b[1], b[2], b[3], tuple(2 * k for k in b[4]), 2 * b[5])
            for b in BEARINGS]
    direct = Assembly(subs(hull, shaft), connectors(bearings=bear)).couple(OUTPUTS, INPUTS, freq=FREQ).data
    assert fe.rel_err_per_line(sc.frfs[1].data, direct).max() < TOL
    dm = asm.sweep("stern", "damping", [0.0, 500.0], OUTPUTS, INPUTS, freq=FREQ, kind="accelerance")
    bear = [b if b[0] != "stern" else (b[0], b[1], b[2], b[3], b[4], 500.0) for b in BEARINGS]
    direct = Assembly(subs(hull, shaft), connectors(bearings=bear)).couple(OUTPUTS, INPUTS, "accelerance",
                                                                           freq=FREQ).data
    assert fe.rel_err_per_line(dm.frfs[1].data, direct).max() < TOL


def test_sweep_keeps_rigid_rows_of_the_swept_connector():
    hull, shaft, _, _ = models()
    rigid_axial = [b if b[0] != "thrust" else (b[0], b[1], b[2], b[3], (np.inf,) + b[4][1:], b[5]) for b in BEARINGS]
    asm = Assembly(subs(hull, shaft), connectors(bearings=rigid_axial))
    sw = asm.sweep("thrust", "stiffness", [1e6, 4e7], OUTPUTS, INPUTS, freq=FREQ, directions=[1, 2])
    for v, frf in zip([1e6, 4e7], sw.frfs, strict=True):
        bear = [b if b[0] != "thrust" else (b[0], b[1], b[2], b[3], (np.inf, v, v), b[5]) for b in BEARINGS]
        direct = Assembly(subs(hull, shaft), connectors(bearings=bear)).couple(OUTPUTS, INPUTS, freq=FREQ).data
        assert fe.rel_err_per_line(frf.data, direct).max() < TOL
    with pytest.raises(ConfigError, match="do not fit"):
        asm.sweep("thrust", "stiffness", [1e6], OUTPUTS, INPUTS, freq=FREQ, directions=[3])
    named = asm.sweep("thrust", "stiffness", [1e6, 4e7], OUTPUTS, INPUTS, freq=FREQ, directions=["Y", "Z"])
    assert np.array_equal(named.frfs[1].data, sw.frfs[1].data)
    with pytest.raises(ConfigError, match="no row in direction"):
        asm.sweep("stern", "stiffness", [1e6], OUTPUTS, INPUTS, freq=FREQ, directions=["X"])


def test_sweep_complex_stiffness_and_damping_equal_monolithic_per_line():
    """Loss-factor stiffness k (1 + j eta) swept on a base with damping, one line per chunk and one chunk."""
    hull, shaft, _, _ = models()
    f = FREQ[::15]
    asm = Assembly(subs(hull, shaft), connectors())
    eta = 0.05
    values = [2e7 * (1 + 1j * eta), 8e7 * (1 + 1j * eta)]
    for memory_mb in (None, 1e-6):
        sw = asm.sweep("thrust", "stiffness", values, OUTPUTS, INPUTS, freq=f, directions=["X"],
                       memory_mb=memory_mb)
        for v, frf in zip(values, sw.frfs, strict=True):
            # monolithic truth: on the line w the loss part k eta acts as a viscous damper k eta / w
            for j, fj in enumerate(f):
                c_eq = 50.0 + v.imag / (2 * np.pi * fj)
                thrust = ([hull.index(8, a) for a in range(3)], [hull.n + shaft.index(109, a) for a in range(3)],
                          np.diag((v.real, 2.5e7, 2.5e7)), np.diag((c_eq, 50.0, 50.0)))
                rec = fe.monolithic([hull, shaft], [thrust] + _springs(hull, shaft, BEARINGS[:2]))[0]
                want = truth(rec, [hull, shaft], freq=f[j:j + 1])
                assert fe.rel_err_per_line(frf.data[j:j + 1], want).max() < TOL
    # damping of the Y rows of two connectors at once (each keeps its stiffness and its other dampers)
    dm = asm.sweep(["stern", "thrust"], "damping", [0.0, 3e3 + 0j], OUTPUTS, INPUTS, freq=f, directions=["Y"])
    springs = []
    for name, sn, hn, axes, ks, c in BEARINGS:
        cs = [3e3 if (name != "intermediate" and g == 1) else c for g in axes]
        springs.append(([hull.index(hn, g) for g in axes], [hull.n + shaft.index(sn, g) for g in axes],
                        np.diag(ks), np.diag(cs)))
    want = truth(fe.monolithic([hull, shaft], springs)[0], [hull, shaft], freq=f)
    assert fe.rel_err_per_line(dm.frfs[1].data, want).max() < TOL


def _springs(hull, shaft, bearings):
    return [([hull.index(hn, g) for g in axes], [hull.n + shaft.index(sn, g) for g in axes], np.diag(ks),
             c * np.eye(len(ks))) for name, sn, hn, axes, ks, c in bearings]


def test_sweep_argument_errors():
    hull, shaft, _, _ = models()
    rigid_thrust = Assembly(subs(hull, shaft), connectors({"thrust": "rigid"}))
    with pytest.raises(ConfigError, match="'thrust' is rigid"):
        rigid_thrust.sweep("thrust", "stiffness", [1e7], OUTPUTS, INPUTS, freq=FREQ)
    with pytest.raises(ConfigError, match="directions apply"):
        rigid_thrust.sweep("stern", "scale", [2.0], OUTPUTS, INPUTS, freq=FREQ, directions=[0])
    with pytest.raises(ConfigError, match="no connector named 'sterm'"):
        rigid_thrust.sweep("sterm", "stiffness", [1e7], OUTPUTS, INPUTS, freq=FREQ)
    with pytest.raises(ConfigError, match="2 numbers"):
        rigid_thrust.sweep("stern", "stiffness", [[1e7, 1e7, 1e7]], OUTPUTS, INPUTS, freq=FREQ)


def test_partly_infinite_stiffness_is_refused():
    k = np.full((len(FREQ), 2), 1e7)
    k[:10, 1] = np.inf
    con = Connector("stern", ["hull/6:+Y", "hull/6:+Z"], ["shaft/103:+Y", "shaft/103:+Z"], stiffness=k, freq=FREQ)
    with pytest.raises(ConfigError, match=r"'stern'.*row 1 \(\+Z\).*infinite on some lines.*Hz"):
        con.impedance(FREQ)


def test_sweep_axial_mode_shifts_up_with_thrust_stiffness():
    hull, shaft, _, _ = models()
    f = np.linspace(20, 1200, 1200)
    asm = Assembly(subs(hull, shaft), connectors())
    sw = asm.sweep("thrust", "stiffness", [1e7, 1e9], ["shaft/101:+X"], ["shaft/101:+X"], freq=f, directions=[0])
    # first peak of the axial driving-point FRF belongs to the shaft's axial mode on the thrust bearing
    from hybridfbsm.peaks import pick_peaks
    low, high = (pick_peaks(frf, method="sum").frequency_hz[0] for frf in sw.frfs)
    assert high > 1.5 * low


def test_decouple_recovers_hull():
    hull, shaft, _, _ = models()
    rec = mono(hull, shaft)
    parts = [hull, shaft]
    dofs = [f"hull/{n}:+{AX[a]}" for n in (2, 6, 7, 8, 11) for a in range(3)] + \
           [f"shaft/{sn}:+{AX[g]}" for _, sn, _, axes, _, _ in BEARINGS for g in axes]
    Y = truth(rec, parts, dofs, dofs)
    labels = [Dof.parse(d).label if d.startswith("shaft") else
              f"{Dof.parse(d).node}:{Dof.parse(d).direction}" for d in dofs]
    asm_frf = FRF(FREQ, Y, labels, labels)
    iface = [f"{sn}:+{AX[g]}" for _, sn, _, axes, _, _ in BEARINGS for g in axes]
    outs = ["2:+X", "6:+Y", "11:+Z"]
    res = decouple(Substructure("assembly", asm_frf),
                   Substructure.from_matrices("shaft", shaft.M, shaft.K, shaft.dofs, shaft.C),
                   iface, outs, outs)
    want = fe.receptance(hull, FREQ, [hull.index(2, 0), hull.index(6, 1), hull.index(11, 2)],
                         [hull.index(2, 0), hull.index(6, 1), hull.index(11, 2)])
    assert fe.rel_err_per_line(res.data, want).max() < 1e-8


def test_ill_conditioning_warns_and_regularises():
    hull, shaft, _, _ = models()
    cons = connectors({"thrust": "rigid"}) + [Connector("thrust twin", ["hull/8:+X"], ["shaft/109:+X"], rigid=True)]
    asm = Assembly(subs(hull, shaft), cons)
    with pytest.warns(IllConditionedWarning, match="thrust twin") as rec:
        with pytest.raises(SingularInterfaceError, match="regularise"):
            asm.couple(OUTPUTS, INPUTS, freq=FREQ[:20])
    assert "Hz" in str(rec[0].message)
    with pytest.warns(IllConditionedWarning, match="thrust twin"):
        res = asm.couple(OUTPUTS, INPUTS, freq=FREQ[:20], regularise=1e-10)
    assert np.all(res.cond > 1e8)
    reg = asm.couple(OUTPUTS, INPUTS, freq=FREQ[:20], regularise=1e-10, diagnostics=False)
    want = Assembly(subs(hull, shaft), connectors({"thrust": "rigid"})).couple(OUTPUTS, INPUTS, freq=FREQ[:20])
    assert fe.rel_err_per_line(reg.data, want.data).max() < 1e-6


# ----------------------------------------------------------------- errors
def test_unknown_dof_in_connector():
    hull, shaft, _, _ = models()
    with pytest.raises(DofMismatchError, match="999"):
        Assembly(subs(hull, shaft), [Connector("bad", ["hull/999:+X"], ["shaft/101:+X"], stiffness=1.0)])
    with pytest.raises(DofMismatchError, match="no substructure named 'hul'"):
        Assembly(subs(hull, shaft), [Connector("bad", ["hul/1:+X"], ["shaft/101:+X"], stiffness=1.0)])


def test_interface_dof_missing_from_measured_substructure():
    hull, shaft, _, _ = models()
    frf = measured_hull(hull, drop_input="6:+Y")
    sb = [Substructure("hull", frf, units="g/N"),
          Substructure.from_matrices("shaft", shaft.M, shaft.K, shaft.dofs, shaft.C)]
    with pytest.raises(DofMismatchError, match="connector 'stern'.*excitation"):
        Assembly(sb, connectors()).couple(OUTPUTS, INPUTS)
    with pytest.raises(DofMismatchError, match="requested output"):
        Assembly([Substructure("hull", measured_hull(hull), units="g/N"), sb[1]], connectors()).couple(
            ["hull/3:+X"], INPUTS)
    with pytest.raises(DofMismatchError, match="no DOF at node 4"):
        Assembly([Substructure("hull", measured_hull(hull), units="g/N"), sb[1]], connectors()).couple(
            ["hull/4:+X"], INPUTS)


def test_grids_checked_and_resampled_only_when_asked():
    hull, shaft, _, _ = models()
    fa = np.linspace(2, 100, 50)
    fb = np.linspace(3, 150, 60)
    sa = Substructure("hull", measured_hull(hull, fa), units="g/N")
    frf_s = FRF(fb, fe.receptance(shaft, fb), shaft.dofs.labels, shaft.dofs.labels)
    sb = Substructure("shaft", frf_s)
    asm = Assembly([sa, sb], connectors())
    with pytest.raises(GridError, match="differ"):
        asm.couple(OUTPUTS, INPUTS)
    res = asm.couple(OUTPUTS, INPUTS, resample=True)
    assert res.freq[0] >= 3 and res.freq[-1] <= 100
    far = Substructure("shaft", FRF(fb + 200, frf_s.data, frf_s.outputs, frf_s.inputs))
    with pytest.raises(GridError, match="do not overlap"):
        Assembly([sa, far], connectors()).couple(OUTPUTS, INPUTS, resample=True)
    with pytest.raises(GridError, match="resample=True"):
        asm.couple(OUTPUTS, INPUTS, freq=np.linspace(4, 90, 7))


def test_connector_forms_through_the_api():
    """Matrix impedance, infinite (rigid) rows and connectors located by position."""
    m = Connector("t", ["hull/8:+X", "hull/8:+Y"], ["shaft/109:+X", "shaft/109:+Y"],
                  matrix=np.array([[1.0, 0.1], [0.1, 2.0 + 0.1j]]))
    assert m.impedance(np.array([1.0])).shape == (1, 2, 2) and not m.is_diagonal
    hull, shaft, _, _ = models()
    stern = Connector("stern", ["hull/6:+Y", "hull/6:+Z"], ["shaft/103:+Y", "shaft/103:+Z"],
                      stiffness=[np.inf, 1.1e7])
    assert stern.rigid_rows().tolist() == [True, False]
    at = Connector.at_points("stern", ("hull", hull.nodes[6]), ("shaft", shaft.nodes[103]), "YZ",
                             stiffness=[1.1e7, 1.1e7], damping=20.0)
    asm = Assembly(subs(hull, shaft), [at])
    assert [d.full_label for d in asm.connectors[0].dofs_b] == ["shaft/103:+Y", "shaft/103:+Z"]


def test_docs_example_runs(capsys):
    text = (pathlib.Path(__file__).parents[1] / "docs" / "coupling.md").read_text()
    code = re.search(r"## 1\. A worked example.*?```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "docs/coupling.md", "exec"), {})
    out = capsys.readouterr().out
    assert "FRF(accelerance, 396 lines" in out and "87.6" in out
