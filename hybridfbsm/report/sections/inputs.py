"""Report section of the inputs stage: what went in (files, hashes, connectors, versions)."""
from __future__ import annotations

import platform

import numpy as np

from ...pipeline.result import JobResult
from ..document import Report


def _inputs_section(rep: Report, res: JobResult):
    import pandas as pd
    import scipy

    inp = res.inputs
    rep.heading("What went in")
    rows = [{"role": "job", "file": str(res.job.path), "sha256": inp.job_sha256[:16] + "..."}]
    rows += [{"role": k, "file": str(p), "sha256": inp.hashes[k][:16] + "..."} for k, p in inp.files.items()]
    speed = res.job.settings.shaft.speed_rpm
    rows.append({"role": "shaft speed", "file": "not given ([shaft] speed_rpm)" if speed is None else
                 f"{speed:g} rpm ([shaft] speed_rpm)", "sha256": ""})
    rep.table("inputs", pd.DataFrame(rows), "Input files and their SHA-256 hashes (in full in summary.json); the "
              "shaft speed picks the coefficients of bearing tables against speed")
    rep.table("connectors", res.setup.connector_frame(inp.freq[0]),
              "Bearing connectors (nominal stiffness of the shaft configuration)")
    rep.text(f"Band {inp.freq[0]:g}-{inp.freq[-1]:g} Hz, {len(inp.freq)} lines; result kind "
             f"{res.prediction.frf.kind}. hybridfbsm {res.version}, numpy {np.__version__}, scipy "
             f"{scipy.__version__}, Python {platform.python_version()}. Job: {res.job.path}.", "note")
