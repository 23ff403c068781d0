"""The coupled prediction and the bearing forces, written where a lab's own tools can read them.

The report folder holds:

* ``predicted.uff``: the coupled FRFs (the job's ``[output] kind``, SI) at
  the test's outputs and inputs plus the ``[output] export`` extra outputs,
  as UFF datasets 151, 164, 2411 (node geometry, global frame, m) and one
  dataset 58 per output/input pair;
* ``predicted.h5``: the same FRFs in our HDF5 schema (docs/formats.md);
* ``bearing_forces.csv``: the force through each bearing row per unit
  input force (N/N; N m/N for a rotational row), one column pair (real,
  imaginary) per row and input; the same data as the report's load paths.

With the job's uncertainty stage, ``predicted.h5`` also holds the
first-order bands per value (datasets ``std``, ``lower_95``, ``upper_95``,
docs/formats.md) and two CSVs give the frequency bands:
``mode_frequency_bands.csv`` (per paired mode) and
``peak_frequency_bands.csv`` (per predicted peak).

``hybridfbsm inspect predicted.uff`` and ``pyuff.UFF("predicted.uff")`` read
them back.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .frf import FRF


@dataclass(eq=False)
class Export:
    """Predicted FRFs and bearing forces to write.

    Attributes
    ----------
    predicted : FRF
    forces : dict
        'bearing:dir' -> (n_f, n_in) complex (N/N).
    inputs : list of str
        Names of the force columns.
    """

    predicted: FRF
    forces: dict
    inputs: list

    def write(self, folder, uncertainty=None) -> list[Path]:
        """Write predicted.uff, predicted.h5 and bearing_forces.csv into ``folder``; returns the paths.

        With ``uncertainty`` (the job's :class:`~hybridfbsm.pipeline.stages.uncertainty.UncertaintyResult`),
        predicted.h5 gets the bands per value and the two frequency-band CSVs are written too.
        """
        from . import importers

        folder = Path(folder)
        paths = [folder / "predicted.uff", folder / "predicted.h5", folder / "bearing_forces.csv"]
        importers.write(self.predicted, paths[0], description="hybridfbsm coupled prediction")
        if uncertainty is None:
            importers.write(self.predicted, paths[1])
        else:
            tmp = folder / ".predicted.h5.tmp.h5"
            importers.write(self.predicted, tmp)
            self._bands_h5(tmp, uncertainty)
            tmp.replace(paths[1])
        self._forces_csv(paths[2])
        if uncertainty is not None:
            paths += [_mode_bands_csv(folder / "mode_frequency_bands.csv", uncertainty),
                      _peak_bands_csv(folder / "peak_frequency_bands.csv", uncertainty)]
        return paths

    def band_arrays(self, uncertainty) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``std``, ``lower_95``, ``upper_95`` (n_f, n_out, n_in) on the exported rows (NaN where no band).

        The uncertainty stage's bands are at the test's outputs and inputs; an
        ``[output] export`` extra output has none.
        """
        u, pred = uncertainty, self.predicted
        shape = pred.data.shape
        std, lo, hi = (np.full(shape, np.nan) for _ in range(3))
        rows = {lab: k for k, lab in enumerate(u.frf.outputs)}
        cols = {lab: k for k, lab in enumerate(u.frf.inputs)}
        for o, do in enumerate(pred.outputs):
            ko = rows.get(do.full_label, rows.get(do.label))
            for i, di in enumerate(pred.inputs):
                ki = cols.get(di.full_label, cols.get(di.label))
                if ko is None or ki is None:
                    continue
                std[:, o, i] = u.frf.std[:, ko, ki]
                lo[:, o, i], hi[:, o, i] = u.band.lower[:, ko, ki], u.band.upper[:, ko, ki]
        return std, lo, hi

    def _bands_h5(self, path: Path, uncertainty):
        import h5py

        std, lo, hi = self.band_arrays(uncertainty)
        level = float(uncertainty.band.level)
        with h5py.File(path, "a") as f:
            for name, arr, what in (("std", std, "standard deviation of the complex value, sqrt(E|dY|^2)"),
                                    ("lower_95", lo, f"lower limit of the {100 * level:g} % band on |value|"),
                                    ("upper_95", hi, f"upper limit of the {100 * level:g} % band on |value|")):
                d = f.create_dataset(name, data=arr, dtype="f8")
                d.attrs["units"] = f["data"].attrs.get("units", "")
                d.attrs["content"] = what
                d.attrs["level"] = level
                d.attrs["variance_from"] = str(uncertainty.settings.get("variance_from", ""))

    def _forces_csv(self, path: Path):
        freq = self.predicted.freq
        cols, head = [freq], ["freq_hz"]
        for k, v in self.forces.items():
            for j, name in enumerate(self.inputs):
                cols += [v[:, j].real, v[:, j].imag]
                head += [f"{k} per {name} re", f"{k} per {name} im"]
        tmp = path.with_name(f".{path.name}.tmp")
        np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=",".join(head), comments="",
                   fmt="%.12e")
        tmp.replace(path)

    def summary(self) -> dict:
        """JSON part: what is exported (the band files are added by the report when the job has bands)."""
        return {"export": {"files": ["predicted.uff", "predicted.h5", "bearing_forces.csv"],
                           "outputs": self.predicted.outputs.labels, "inputs": self.predicted.inputs.labels}}


def _write_csv(path: Path, frame) -> Path:
    tmp = path.with_name(f".{path.name}.tmp")
    frame.to_csv(tmp, index=False, float_format="%.10g")
    tmp.replace(path)
    return path


def mode_bands_frame(uncertainty):
    """Per paired mode: test and predicted frequency (Hz), error %, 95 % half-width % and band limits (Hz)."""
    table = uncertainty.to_frame().copy()
    if not len(table):
        import pandas as pd

        return pd.DataFrame(columns=["tag", "test_freq_hz", "model_freq_hz", "error_percent", "half_width_percent",
                                     "freq_low_hz", "freq_high_hz", "explained"])
    half = table["half_width_percent"].astype(float)
    table.insert(table.columns.get_loc("half_width_percent") + 1, "freq_low_hz",
                 table["model_freq_hz"] * (1 - half / 100))
    table.insert(table.columns.get_loc("freq_low_hz") + 1, "freq_high_hz", table["model_freq_hz"] * (1 + half / 100))
    return table


def _mode_bands_csv(path: Path, uncertainty) -> Path:
    return _write_csv(path, mode_bands_frame(uncertainty))


def _peak_bands_csv(path: Path, uncertainty) -> Path:
    import pandas as pd

    p = uncertainty.peaks
    return _write_csv(path, pd.DataFrame({
        "frequency_hz": p.frequency, "freq_low_hz": p.frequency_band[:, 0], "freq_high_hz": p.frequency_band[:, 1],
        "frequency_std_hz": p.frequency_std, "damping": p.damping, "damping_low": p.damping_band[:, 0],
        "damping_high": p.damping_band[:, 1], "found_fraction": p.found}))


def __getattr__(name):
    if name in ("prediction_export", "_with_coord"):
        raise AttributeError(f"hybridfbsm.export.{name} moved to hybridfbsm.pipeline.stages.export.{name} (the job "
                             "stage adapter; see CHANGELOG.md)")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
