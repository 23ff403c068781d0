"""Lab-style UFF writer of the sample data (151, 164, 15 via pyuff; 58b single precision by hand)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hybridfbsm.dofs import DofTable

TEST_DATE = ("12-Dec-18", "10:00:00")   # fixed, so that the files are reproducible byte for byte


def _line80(text: str) -> str:
    return f"{text[:80]:<80}\n"


def _record_58b(ids, ftype, rsp, ref, ent, values: np.ndarray, freq: np.ndarray, coherence: bool) -> bytes:
    """One dataset 58b record, single precision, even abscissa (what a lab system exports)."""
    x0, dx = float(freq[0]), float(freq[1] - freq[0])
    if coherence:
        ord_type, arr = 2, np.asarray(values, "<f4")
        axes = ["%10d%5d%5d%5d %-20s %-20s\n" % (18, 0, 0, 0, "Frequency", "Hz"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "Coherence", "NONE"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "NONE", "NONE"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "NONE", "NONE")]
    else:
        ord_type = 5
        arr = np.empty(2 * len(values), "<f4")
        arr[0::2], arr[1::2] = values.real, values.imag
        axes = ["%10d%5d%5d%5d %-20s %-20s\n" % (18, 0, 0, 0, "Frequency", "Hz"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (12, 1, 0, 0, "Acceleration", "g"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (13, 0, 1, 0, "Force", "N"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "NONE", "NONE")]
    data = arr.tobytes()
    head = ("    -1\n" + f"{58:6d}b{1:6d}{2:6d}{11:12d}{len(data):12d}{0:6d}{0:6d}{0:12d}{0:12d}\n"
            + "".join(_line80(s) for s in ids)
            + "%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d\n" % (ftype, 1, 0, 0, ent[0][:10], rsp.node, rsp.uff_code,
                                                          ent[1][:10], ref.node, ref.uff_code)
            + "%10d%10d%10d%13.5e%13.5e%13.5e\n" % (ord_type, len(freq), 1, x0, dx, 0.0) + "".join(axes))
    return head.encode("ascii") + data + b"\n    -1\n"


def write_lab_uff(path: Path, title: str, description: str, nodes: dict, outputs: DofTable, inputs: DofTable,
                  data_g: np.ndarray, freq: np.ndarray, entities=None, coherence: np.ndarray | None = None) -> None:
    """A lab-style UFF: 151 header, 164 units, 15 node coordinates, one 58b per FRF (g/N).

    pyuff writes 151, 164 and 15; the 58b records are written here because
    pyuff writes binary data in double precision only.
    """
    import pyuff

    tmp = path.with_suffix(".tmp.uff")
    if tmp.exists():
        tmp.unlink()
    u = pyuff.UFF(str(tmp))
    ids = sorted(nodes)
    xyz = np.array([nodes[n] for n in ids], float)
    d, t = TEST_DATE
    h151 = pyuff.prepare_151(model_name=title, description=description, db_app="hybridfbsm sample data",
                             date_db_created=d, time_db_created=t, date_db_saved=d, time_db_saved=t,
                             program="make_sample_data.py")
    h151.update(date_file_written=d, time_file_written=t)   # the keys pyuff's writer reads
    u.write_sets([h151,
                  pyuff.prepare_164(units_code=1, units_description="SI - mks (Newton)", temp_mode=2,
                                    length=1.0, force=1.0, temp=1.0, temp_offset=273.15),
                  pyuff.prepare_15(node_nums=ids, def_cs=[0] * len(ids), disp_cs=[0] * len(ids),
                                   color=[1] * len(ids), x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2])],
                 mode="overwrite")
    entities = entities or (lambda dof: "NONE")
    n_rec = len(outputs) * len(inputs)
    with open(tmp, "ab") as fh:
        k = 0
        for i, o in enumerate(outputs):
            for j, r in enumerate(inputs):
                k += 1
                ids5 = [f"FRF {o.label} / {r.label}", title, f"{d} {t}", f"record {k} of {n_rec}", "NONE"]
                fh.write(_record_58b(ids5, 4, o, r, (entities(o), entities(r)), data_g[:, i, j], freq, False))
                if coherence is not None:
                    ids5[0] = f"Coherence {o.label} / {r.label}"
                    fh.write(_record_58b(ids5, 6, o, r, (entities(o), entities(r)), coherence[:, i, j], freq, True))
    tmp.replace(path)

