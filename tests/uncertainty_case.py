"""A small synthetic hybrid case for the uncertainty tests: a 'measured' 4-node
lumped FE structure (virtual point from 3 triaxial sensor nodes, rotated frame)
coupled through an elastic 3-direction bearing to a 2-node modelled shaft."""
import numpy as np

from hybridfbsm.coupling import Connector, Substructure
from hybridfbsm.dofs import Dof, DofTable, dof_list
from hybridfbsm.frf import FRF
from hybridfbsm.interface import Frame, VirtualPoint
from hybridfbsm.uncertainty import HybridModel

COORDS = {1: (0.1, 0.0, 0.0), 2: (0.0, 0.1, 0.0), 3: (0.0, 0.0, 0.1), 4: (0.5, 0.2, 0.1)}


def measured_frf(freq, coherence=None):
    """Accelerance (SI) of the 12-DOF lumped structure, all DOFs as outputs and inputs."""
    rng = np.random.default_rng(7)
    n = 12
    A = rng.standard_normal((n, n))
    K = 2e5 * (A @ A.T / n + 0.5 * np.eye(n))
    M = np.diag(rng.uniform(0.5, 2.0, n))
    C = 2e-5 * K + 1.0 * M
    w = 2 * np.pi * freq
    Y = np.linalg.inv(K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None])
    dofs = DofTable([Dof(node, ax, 1, "", COORDS[node]) for node in (1, 2, 3, 4) for ax in range(3)])
    coh = None if coherence is None else np.broadcast_to(coherence, Y.shape).copy()
    return FRF(freq, -(w ** 2)[:, None, None] * Y, dofs, dofs, "accelerance", coherence=coh, source="synthetic.h5")


def model(freq, coherence=None, points=True):
    """The HybridModel: measured side 'hull' (VP node 9), 'shaft' nodes 11, 12."""
    frf = measured_frf(freq, coherence)
    vps = [VirtualPoint.from_nodes("seat", 9, (0.0, 0.0, 0.0), frf, [1, 2, 3], [1, 2, 3], n_dof=3)] if points else []
    m2 = np.diag([3.0, 3.0, 3.0, 2.0, 2.0, 2.0])
    k = 4e5
    K2 = k * np.block([[np.eye(3), -np.eye(3)], [-np.eye(3), np.eye(3)]])
    shaft = Substructure.from_matrices("shaft", m2, K2, dof_list([11, 12], "XYZ"), C=1e-4 * K2)
    hull_node = 9 if points else 1
    con = Connector("bearing", [f"hull/{hull_node}:+X", f"hull/{hull_node}:+Y", f"hull/{hull_node}:-Z"],
                    ["shaft/11:+X", "shaft/11:+Y", "shaft/11:-Z"], stiffness=[3e5, 5e5, 8e5], damping=50.0)
    return HybridModel(frf, "hull", vps, [shaft], [con], Frame.from_axes(x="+Y", y="+Z"))
