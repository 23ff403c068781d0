"""A small FE layer: Timoshenko beams, lumped items, connectors, assembly.

- :mod:`.beam`: 3-D Timoshenko beam element (solid and hollow circular
  sections, Cowper shear coefficients; stepped shafts are chains of
  elements with their own sections).
- :mod:`.lumped`: point masses with inertia, springs/dampers (per direction
  or full complex 6x6), rigid offsets.
- :mod:`.assembly`: :class:`ModelBuilder` (nodes, elements, constraints) ->
  :class:`FEModel`.
- :mod:`.model`: :class:`FEModel` (sparse M, K, C, H, a DOF table, modes,
  FRFs by :func:`direct_receptance` or modal superposition).
- :mod:`.blade`: the harmonic blade-array element (separate module).
"""
from .assembly import Element, ModelBuilder
from .beam import Section, circular_section, cowper_circular, timoshenko_local
from .lumped import offset_transform, point_mass
from .model import Damping, Eigen, FEModel, direct_receptance

__all__ = ["ModelBuilder", "direct_receptance", "Damping", "Eigen", "Element", "FEModel", "Section", "circular_section",
           "cowper_circular", "timoshenko_local", "offset_transform", "point_mass"]
