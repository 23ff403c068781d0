"""Old import path of the report sections, kept for one release (CHANGELOG.md): use :mod:`hybridfbsm.report`."""
from .pipeline.stages.sweeps import is_decade
from .report.build import build_report  # noqa: F401
from .report.sections.common import _file_label, _show_outputs, _ylabel  # noqa: F401
from .report.sections.export import export_section  # noqa: F401
from .report.sections.predict import _mode_marks  # noqa: F401
from .report.sections.reliability import vp_reliability_section  # noqa: F401
from .report.sections.setup import _shaft_driving_points  # noqa: F401
from .report.sections.sweeps import _sweep_condition, _sweep_section  # noqa: F401

_decade = is_decade  # the name earlier code and tests use
