"""The report reads at a glance: long per-value tables are linked to their CSV, short ones shown inline.

Truth: the written files themselves (the CSV read back holds every row; the HTML holds the link and not the rows).
"""
import re

import numpy as np
import pandas as pd
from job_stub import JobStub, two_dof_setup

from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages.sweeps import sweep_study
from hybridfbsm.report import Report
from hybridfbsm.report.sections.sweeps import _sweep_section


def _rows_in_html(html: str) -> int:
    return len(re.findall(r"<tr", html))


def test_a_long_table_is_linked_and_a_short_one_shown(tmp_path):
    rep = Report("t")
    long = pd.DataFrame({"value": np.arange(500.0), "peak_hz": np.linspace(1, 2, 500)})
    rep.table("long", long, "Every peak at every value")
    rep.table("short", long.head(3), "Three rows")
    page = rep.write(tmp_path / "out").read_text()
    assert "<a href='tables/long.csv'>tables/long.csv</a>" in page and "500 rows" in page
    assert _rows_in_html(page) == 4  # the short table's header and three rows; none of the long one
    back = pd.read_csv(tmp_path / "out" / "tables" / "long.csv")
    pd.testing.assert_frame_equal(back, long)
    assert "<a href='tables/short.csv'>" in page


def test_a_sweeps_every_peak_table_goes_to_its_csv_even_when_short(tmp_path):
    """The 2-DOF sweep case (closed-form peaks): its per-value peak table is linked, its track table inline."""
    st, d_in = two_dof_setup(np.linspace(2.0, 60.0, 1200))
    job = JobStub({"sweep": [{"name": "s", "bearing": "b", "directions": ["X"], "range": [1e5, 1e6], "n": 10,
                              "also": [], "input": "axial", "outputs": ["hull/1:+X", "shaft/2:+X"]}]})
    res = JobResult(job)
    res.sweeps = [sweep_study(st, job, 0, {"axial": d_in})]
    rep = Report("sweep")
    _sweep_section(rep, res)
    page = rep.write(tmp_path / "out").read_text()
    peaks = pd.read_csv(tmp_path / "out" / "tables" / "sweep_1_b_peaks.csv")
    assert len(peaks) == sum(len(p) for p in res.sweeps[0].peaks) == 20  # two peaks at each of ten values
    assert "<a href='tables/sweep_1_b_peaks.csv'>" in page and f"{len(peaks)} rows" in page
    assert _rows_in_html(page) == 1 + len(res.sweeps[0].to_frame())  # only the track table is inline
