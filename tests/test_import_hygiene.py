"""Importing the maths modules loads neither matplotlib nor pandas, and sets nothing global."""
import subprocess
import sys

import pytest

_CHECK = """
import sys
import {module}
heavy = sorted(m for m in ("matplotlib", "pandas") if m in sys.modules)
print(",".join(heavy))
"""


@pytest.mark.parametrize("module", ["hybridfbsm", "hybridfbsm.coupling", "hybridfbsm.peaks", "hybridfbsm.jobs",
                                    "hybridfbsm.stages", "hybridfbsm.results", "hybridfbsm.correlate",
                                    "hybridfbsm.report", "hybridfbsm.plots", "hybridfbsm.cli"])
def test_import_loads_neither_matplotlib_nor_pandas(module):
    out = subprocess.run([sys.executable, "-c", _CHECK.format(module=module)], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "", f"import {module} loaded {out.stdout.strip()}"


def test_a_figure_leaves_the_matplotlib_backend_and_pyplot_alone():
    """No matplotlib.use() and no pyplot: the backend setting is still unresolved after a figure."""
    code = ("import io, sys, matplotlib\n"
            "before = dict.get(matplotlib.rcParams, 'backend')\n"
            "from hybridfbsm import plots\n"
            "plots.plot_condition([1.0, 2.0], [1.0, 3.0]).savefig(io.BytesIO(), format='png')\n"
            "print(dict.get(matplotlib.rcParams, 'backend') == before, 'matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "False"]
