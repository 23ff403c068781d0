"""FRF-based substructuring: kernels on arrays and the object layer on top.

Coupled receptance of substructures joined by connectors (signed Boolean
``B``, one row per connector direction, +1 at the DOF on side a, -1 at the
DOF on side b)::

    elastic:  Y_c = Y - Y B^T (I + Z B Y B^T)^-1 Z B Y
    rigid:    Y_c = Y - Y B^T (B Y B^T)^-1 B Y                 (LM-FBS)

Only the rows ``o`` and columns ``i`` asked for are computed. With ``c`` the
interface DOFs, ``P = Y[o,c] B^T``, ``G = B Y[c,c] B^T`` and ``Q = B Y[c,i]``,
every case is one interface system per frequency line::

    A lambda = S Q,    A = D + S G,    Y_c[o,i] = Y[o,i] - P lambda

where, row by row, a rigid row has ``D = 0, S = I`` and an elastic row has
``D = I, S = Z`` (so no inverse of Z is ever needed and zero stiffness
simply leaves a direction unjoined).

Layout
------
:mod:`.kernels` (plain ndarrays, frequency first, SI receptance):
    :func:`interface_system`, :func:`solve_interface`,
    :func:`interface_condition`, :func:`couple_reduced`,
    :func:`couple_subset`, :func:`couple`, :func:`elastic_couple`,
    :func:`lmfbs`, :func:`decouple_arrays`, :func:`sweep_reduced`.
:mod:`.sources`: :class:`Substructure` (FRFs, modes or matrices).
:mod:`.bearing`: :class:`BearingSpec` (a shaft model's bearing).
:mod:`.connector`: :class:`Connector` (and :meth:`Connector.from_bearing`).
:mod:`.assembly`: :class:`Assembly`, :func:`decouple`, :func:`coupled_example`.
:mod:`.results`: :class:`CoupledResult`, :class:`SweepResult`.
"""
from .assembly import Assembly, coupled_example, decouple
from .bearing import BearingSpec
from .connector import Connector
from .kernels import (
                      SingularInterfaceError,
                      couple,
                      couple_reduced,
                      couple_subset,
                      decouple_arrays,
                      elastic_couple,
                      interface_condition,
                      interface_system,
                      lmfbs,
                      solve_interface,
                      sweep_reduced,
                      weak_connector_rows,
)
from .results import CoupledResult, SweepResult
from .sources import Substructure

__all__ = ["SingularInterfaceError", "interface_system", "solve_interface", "interface_condition",
           "weak_connector_rows", "couple_reduced", "couple_subset", "couple", "elastic_couple", "lmfbs",
           "decouple_arrays", "sweep_reduced", "Substructure", "BearingSpec", "Connector", "Assembly",
           "CoupledResult", "SweepResult", "decouple", "coupled_example"]
