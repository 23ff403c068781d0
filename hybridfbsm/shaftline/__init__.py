"""The study's propeller-shaft line, built from a TOML configuration.

A solid (or stepped) Timoshenko shaft along +x from the propeller hub, the
lumped rigid coupling, thrust plate and driven coupling, the motor mass on
its mounts (k2) joined to the shaft end through the flexible coupling (k1),
the bearings (stern, intermediate, thrust), and the propeller: either rigid
(Table 3's whole-propeller mass and inertia at the hub) or harmonic blade
arrays of orders 0 and 1 (:mod:`hybridfbsm.fe.blade`) plus the lumped hub
remainder (Table 3 minus the blades' own mass and inertia).

The bearings have two roles: grounded springs for the stand-alone subsystem
(``build(cfg, bearings="grounded")``) and connector definitions for coupling
to a hull (``build(cfg, bearings="free")`` plus :func:`connectors`).

Public API: :func:`load_config`, :func:`build`, :func:`connectors`,
:func:`modes_rows`, :func:`model_frf`, :func:`frf_request`,
:func:`mode_table`, :func:`gap_analysis`. The configuration format is
documented in ``docs/shaft_model.md`` and by ``sample_data/propeller_shaft.toml``.

Layout: :mod:`.config` (schema, reading, layout), :mod:`.build` (the FE
model, the bearings as :class:`~hybridfbsm.coupling.BearingSpec`, model
FRFs), :mod:`.tables` (mode labels, Table 4 matching), :mod:`.gap` (the
Table 4 gap analysis) and :mod:`.examples` (:func:`small_shaft_example`).
"""
from .build import blade_array, build, connectors, frf_request, model_frf, propeller_split, table_files
from .config import GROUP, LABELS, load_config
from .examples import small_shaft_example
from .gap import GAP_PARAMETERS, gap_analysis, main
from .tables import attach_table4, mode_table, modes_rows

__all__ = ["GROUP", "LABELS", "load_config", "build", "connectors", "blade_array", "propeller_split",
           "frf_request", "model_frf", "mode_table", "attach_table4", "modes_rows", "GAP_PARAMETERS",
           "gap_analysis", "main", "small_shaft_example", "table_files"]
