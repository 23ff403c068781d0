"""Frames, DOF matching and virtual points."""
import numpy as np
import pytest

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import ConfigError, DofMismatchError
from hybridfbsm.frf import FRF
from hybridfbsm.interface import Frame, VirtualPoint, apply_virtual_points, dofs_at, frame_map, interface_modes


# ------------------------------------------------------------------ frames
def test_frame_from_axes_shaft_x_is_hull_z():
    f = Frame.from_axes(x="+Z", y="+Y")
    assert np.allclose(f.rotation, [[0, 0, -1], [0, 1, 0], [1, 0, 0]])
    assert np.allclose(f.vector_to_global([1, 0, 0]), [0, 0, 1])
    assert f.handedness == 1.0
    g = Frame.from_dict({"x": "+Z", "y": "+Y", "origin": [1, 2, 3]})
    assert np.allclose(g.point_to_global([1, 0, 0]), [1, 2, 4])
    assert np.allclose(g.point_to_local(g.point_to_global([0.3, -2, 5])), [0.3, -2, 5])
    with pytest.raises(ConfigError):
        Frame(np.ones((3, 3)))


def test_frame_map_permutation_and_signs():
    f = Frame.from_axes(x="+Z", y="+Y")  # local z -> global -X
    local, T = frame_map(f, [Dof(5, 2, 1, "s"), Dof(5, 0, -1, "s"), Dof(5, 3, 1, "s")])
    got = {(d.node, d.axis): T[:, j] for j, d in enumerate(local)}
    assert np.allclose(got[(5, 0)], [1, 0, 0])     # global +Z = local +X
    assert np.allclose(got[(5, 2)], [0, 1, 0])     # global -X = local +Z
    assert np.allclose(got[(5, 5)], [0, 0, -1])    # global RX = local -RZ


def test_frame_map_general_rotation_and_mirror():
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    local, T = frame_map(Frame(R), [Dof(1, 0), Dof(1, 1), Dof(1, 5)])
    assert len(local) == 3 and np.allclose(T[:2, :2], R[:2, :2]) and T[2, 2] == 1.0
    mirror = Frame(np.diag([1.0, 1.0, -1.0]))
    _, Tm = frame_map(mirror, [Dof(1, 2), Dof(1, 3), Dof(1, 5)])
    # z flips; rotations are pseudovectors: RX flips, RZ stays
    assert np.allclose(np.diag(Tm), [-1, -1, 1])


def test_dofs_at_within_tolerance():
    t = DofTable([Dof(1, 0, 1, "h", (0, 0, 0)), Dof(2, 1, 1, "h", (1.0, 0, 0))])
    d = dofs_at(t, (1.0005, 0, 0), "XY", tol=1e-3, group="h")
    assert [(x.node, x.axis) for x in d] == [(2, 0), (2, 1)]
    local = dofs_at(t, (0, 0, 11.0), "+Z", tol=1e-3, frame=Frame.from_axes(x="+Z", y="+Y", origin=(0, 0, 10)))
    assert local[0].node == 2
    with pytest.raises(DofMismatchError, match="nearest"):
        dofs_at(t, (3, 0, 0), "X", tol=1e-3)


# ----------------------------------------------------------- virtual points
def seat(n_dof=6, sensors_per_block=3):
    """Three tri-axial sensors and nine impacts on a bearing seat around (1, 2, 3)."""
    rng = np.random.default_rng(7)
    centre = np.array([1.0, 2.0, 3.0])
    sensors, impacts = [], []
    for k, off in enumerate([(0.1, 0, 0), (0, 0.12, 0.05), (-0.08, -0.05, 0.1)]):
        for a in range(sensors_per_block):
            e = np.eye(3)[a]
            sensors.append((f"{10 + k}:+{'XYZ'[a]}", centre + off, e))
    for j in range(9):
        p = centre + rng.uniform(-0.15, 0.15, 3)
        impacts.append((f"{20 + j}:+X", p, rng.standard_normal(3)))
    return VirtualPoint("stern seat", 900, centre, sensors, impacts, n_dof=n_dof)


def test_exact_recovery_of_rigid_motion():
    vp = seat()
    rng = np.random.default_rng(1)
    u = rng.standard_normal((40, 6, 3)) + 1j * rng.standard_normal((40, 6, 3))  # centre motion per line
    y = vp.R_u[None] @ u
    assert np.allclose(vp.T_u[None] @ y, u, rtol=0, atol=1e-12)
    # channel check by hand: sensor 0 reads e_x . (u + theta x r)
    r = np.array(vp.sensors[0].position) - np.array(vp.centre)
    theta = u[0, 3:, 0]
    assert np.isclose(y[0, 0, 0], (u[0, :3, 0] + np.cross(theta, r))[0])


def _measured(vp, Y_vp, noise, rng):
    data = vp.R_u[None] @ Y_vp @ vp.R_f.T[None]
    scale = np.abs(data).mean()
    data = data + noise * scale * (rng.standard_normal(data.shape) + 1j * rng.standard_normal(data.shape))
    return FRF(np.linspace(1, 40, Y_vp.shape[0]), data, [c.label for c in vp.sensors], [c.label for c in vp.impacts])


def test_virtual_point_frf_exact_and_consistency_falls_with_noise():
    vp = seat()
    rng = np.random.default_rng(2)
    Y_vp = rng.standard_normal((30, 6, 6)) + 1j * rng.standard_normal((30, 6, 6))
    res = apply_virtual_points(_measured(vp, Y_vp, 0.0, rng), [vp])
    assert np.allclose(res.frf.data, Y_vp, rtol=0, atol=1e-12)
    assert res.frf.outputs.labels == ["900:+X", "900:+Y", "900:+Z", "900:+RX", "900:+RY", "900:+RZ"]
    assert np.allclose(res.sensor["stern seat"].overall, 1.0)
    assert np.allclose(res.impact["stern seat"].channel, 1.0)
    figs, chans = [], []
    for noise in (0.01, 0.05, 0.2, 0.5):
        r = apply_virtual_points(_measured(vp, Y_vp, noise, np.random.default_rng(3)), [vp])
        figs.append((r.sensor["stern seat"].mean, r.impact["stern seat"].mean))
        chans.append(r.sensor["stern seat"].channel.mean())
    s_fig, i_fig = zip(*figs, strict=True)
    for falling in (s_fig, i_fig, chans):  # each worse with more noise
        assert all(a > b for a, b in zip(falling[:-1], falling[1:], strict=True))
    assert s_fig[0] > 0.99 and s_fig[-1] < 0.9


def test_three_dof_point_and_kept_channels():
    vp = VirtualPoint("thrust", 950, (0, 0, 0), sensors=[("1:+X", (0, 0, 0), (1, 0, 0)),
                                                          ("2:+Y", (0, 0, 0), (0, 1, 0)),
                                                          ("3:+Z", (0.01, 0, 0), (0, 0, 1)),
                                                          ("4:+Z", (-0.01, 0, 0), (0, 0, 1))], n_dof=3)
    data = np.arange(5 * 5 * 2, dtype=float).reshape(2, 5, 5) + 0j
    frf = FRF([1.0, 2.0], data, ["1:+X", "2:+Y", "3:+Z", "4:+Z", "7:+X"], ["1:+X", "2:+Y", "3:+Z", "4:+Z", "7:+X"])
    res = apply_virtual_points(frf, [vp])
    assert res.frf.outputs.labels == ["950:+X", "950:+Y", "950:+Z", "7:+X"]
    assert len(res.frf.inputs) == 5
    assert np.allclose(res.frf.data[:, 2, :], 0.5 * (data[:, 2, :] + data[:, 3, :]))
    assert np.allclose(res.frf.data[:, 3, :], data[:, 4, :])


def test_virtual_point_from_dict():
    vp = seat()
    spec = {"name": "s", "node": 901, "centre": list(vp.centre), "n_dof": 6, "substructure": "hull",
            "sensors": [{"label": c.label, "position": list(c.position), "direction": list(c.direction)}
                        for c in vp.sensors]}
    got = VirtualPoint.from_dict(spec)
    assert np.allclose(got.T_u, vp.T_u) and not got.impacts
    with pytest.raises(ConfigError, match="unknown keys"):
        VirtualPoint.from_dict({**spec, "centr": [0, 0, 0]})


def test_virtual_point_from_nodes_uses_file_geometry():
    vp = seat()
    Y_vp = np.random.default_rng(5).standard_normal((4, 6, 6)) + 0j
    frf = _measured(vp, Y_vp, 0.0, np.random.default_rng(0))
    outs = [Dof(Dof.parse(c.label).node, Dof.parse(c.label).axis, 1, "", c.position) for c in vp.sensors]
    ins = [Dof(Dof.parse(c.label).node, Dof.parse(c.label).axis, 1, "", c.position) for c in vp.impacts]
    # impacts in the file point along their axis; rebuild the data for that geometry
    frf = FRF(frf.freq, frf.data, outs, ins)
    got = VirtualPoint.from_nodes("seat", 900, vp.centre, frf, sensors=[10, 11, 12])
    assert np.allclose(got.T_u, vp.T_u)
    with pytest.raises(DofMismatchError, match="no translational"):
        VirtualPoint.from_nodes("seat", 900, vp.centre, frf, sensors=[99])


def test_virtual_point_errors():
    with pytest.raises(DofMismatchError, match="determine only"):
        VirtualPoint("bad", 1, (0, 0, 0), sensors=[("1:+X", (0, 0, 0), (1, 0, 0))] * 6)
    vp = seat()
    frf = FRF([1.0], np.zeros((1, 2, 2)), ["10:+X", "10:+Y"], ["20:+X", "21:+X"])
    with pytest.raises(DofMismatchError, match="stern seat"):
        apply_virtual_points(frf, [vp])


def test_interface_modes_rows():
    R = interface_modes(seat().sensors[:1], (1.0, 2.0, 3.0))
    # e = x, r = (0.1, 0, 0): r x e = 0 -> no rotation sensitivity for that channel
    assert np.allclose(R, [[1, 0, 0, 0, 0, 0]])


def test_virtual_point_refuses_a_channel_listed_twice():
    sensors = [("1:+X", (0, 0, 0), (1, 0, 0)), ("2:+Y", (0, 0, 0), (0, 1, 0)), ("3:+Z", (0.01, 0, 0), (0, 0, 1)),
               ("3:-Z", (0.01, 0, 0), (0, 0, -1))]
    vp = VirtualPoint("thrust", 950, (0, 0, 0), sensors=sensors, n_dof=3)
    frf = FRF([1.0], np.ones((1, 3, 1), complex), ["1:+X", "2:+Y", "3:+Z"], ["1:+X"])
    with pytest.raises(DofMismatchError, match="'thrust' lists channel 3:\\+Z twice"):
        apply_virtual_points(frf, [vp])
