"""Where the TPA force errors on the sample's operational run come from, and what channel rules can do.

Run:  python sample_data/tpa_error_study.py [--oracle]     (about 10 s; --oracle adds about 20 s)

The job ``shaft_hull_tpa_job.toml`` inverts the operational responses through
the measured hull FRFs with the impacts reduced to the seats' rigid virtual
points. This script takes the job's own channels, rows and virtual points and
swaps one ingredient at a time for the truth's (``samplegen``), printing the
band-RMS force error against the true forces on the rows carrying at least
5 % of the force power (``hybridfbsm.tpa.force_error``):

1. the error budget: exact seat-centre FRFs; noise-free truth FRFs reduced
   by the job's virtual points (plain and with the test's exponential
   window); the same with seat frames 1000 x stiffer; the measured FRFs;
2. channel and row rules that use only the data (seat / far channels, drop
   the channel of largest relative residual while it exceeds a threshold,
   weights from the channels' variance, the seat sensors' rigid-fit
   consistency, all six virtual-point DOFs as rows, translations-only
   virtual points, the indicators in the inversion, a local quadratic fit of
   the FRFs over +-4 lines);
3. with ``--oracle``: the best channel subset found by greedy backward
   elimination scored on the truth (a bound on any channel-selection rule,
   not a rule).

Results are quoted in docs/tpa.md (section 5, "What limits the forces").
"""
from __future__ import annotations

import argparse
import json
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import make_sample_data as msd  # noqa: E402
from samplegen import lab, operation  # noqa: E402
from samplegen import truth as tr  # noqa: E402

from hybridfbsm.dofs import Dof  # noqa: E402
from hybridfbsm.importers import operational as opio  # noqa: E402
from hybridfbsm.interface import apply_virtual_points  # noqa: E402
from hybridfbsm.pipeline.job import load_job  # noqa: E402
from hybridfbsm.pipeline.result import JobResult  # noqa: E402
from hybridfbsm.pipeline.stages import tpa as st  # noqa: E402
from hybridfbsm.pipeline.stages.bearings import _points  # noqa: E402
from hybridfbsm.pipeline.stages.inputs import read_inputs  # noqa: E402
from hybridfbsm.pipeline.stages.setup import setup  # noqa: E402
from hybridfbsm.tpa import force_error, invert  # noqa: E402


class Study:
    """The job's inputs, the operational data at the lines and helpers to invert any channel set."""

    def __init__(self):
        job = load_job(HERE / "shaft_hull_tpa_job.toml")
        res = JobResult(job)
        res.inputs = read_inputs(job)
        res.setup = setup(res.inputs)
        self.res, self.cfg = res, st.settings(job)
        self.vp, self.var = st._frf_at_seats(res, self.cfg)
        self.rows, _ = st._rows(res)
        self.points = [replace(p, sensors=()) for p in _points(res.inputs)]
        self.data = opio.read(job.file("tpa", "operational"))
        self.freq = self.data.freq_hz.ravel()
        self.labels = self.data.channels.labels
        t = json.loads((HERE / "operational_truth.json").read_text())
        self.F = (np.array(t["forces_on_hull_N"]["re"]) + 1j * np.array(t["forces_on_hull_N"]["im"])
                  ).reshape(len(self.freq), -1)
        left = self.cfg["targets"] + self.cfg["indicators"]
        self.all = [c for c in self.labels if c not in left]
        self.seat = [c for c in self.all if Dof.parse(c).node < 1000]
        self.far = [c for c in self.all if Dof.parse(c).node >= 1000]

    def H(self, frf, chans, rows=None, variance=None):
        """FRFs (n_l, n_c, n_r) from ``rows`` (default the job's) to ``chans`` at the operating lines."""
        io, so = frf.outputs.locate([Dof.parse(c) for c in chans])
        ii, si = frf.inputs.locate(rows or self.rows)
        H = st._at_lines(self.freq, frf.freq, frf.data[:, io][:, :, ii] * so[None, :, None] * si[None, None, :], "")
        if variance is None:
            return H
        return H, st._at_lines(self.freq, frf.freq, variance[:, io][:, :, ii], "")

    def a(self, chans, source=None):
        """Operational responses (n_l, n_c): the file's, or ``source`` (n_l, 49) in the file's channel order."""
        if source is not None:
            return source[:, [self.labels.index(c) for c in chans]]
        s = self.data.sel([Dof.parse(c) for c in chans])
        return s.data.reshape(len(self.freq), -1)

    def error(self, F, truth=None):
        e, counted = force_error(F, self.F if truth is None else truth)
        return e[counted]

    def line(self, name, F, truth=None):
        e, counted = force_error(F, self.F if truth is None else truth)
        rows = [r.label for r, c in zip(self.rows, counted, strict=True) if c]
        print(f"  {name:72s} " + "  ".join(f"{r} {100 * x:5.1f} %" for r, x in zip(rows, e[counted], strict=True)))
        return e[counted]


def truth_case(s: Study, seat=None, errors=None) -> dict:
    """Noise-free operational responses, true forces, exact seat FRFs and the virtual-point FRFs of the truth.

    ``seat`` replaces the seat frames' properties (``samplegen.truth.SEAT``), ``errors`` the instrument errors
    (``samplegen.lab.ERRORS``; the same seed draws the same values for those left on).
    """
    kw = {} if seat is None else {"seat": seat}
    ctx = msd.setup(**kw, **({} if errors is None else {"errors": errors}))
    rows = operation.bearing_rows(ctx["shaft_model"])
    th = ctx["hull"]
    m = tr.build_truth(ctx["hull_model"], ctx["seat_points"], th["sensors"], shaft_model=ctx["shaft_model"], **kw)
    So = np.array([m.point_row(c["group"], c["node"] if c["role"] == "seat sensor" else c["attach"],
                               c["true_position"], c["true_direction"]) for c in th["outputs"]])
    acc, force = operation.respond(m, So, rows, operation.hub_forces().reshape(len(s.freq), 2), s.freq)
    uf = np.unique(s.freq)
    out = {"clean": acc, "F": force, "exact": operation.seat_frf(ctx, rows, s.freq),
           "cal": np.asarray(th["cal_out"], float), "cal_in": th["cal_in"]}
    for key, sigma in (("vp_plain", 0.0), ("vp_window", lab.window_sigma())):
        out[key] = apply_virtual_points(msd.clean_frf(ctx, "hull", uf, sigma), s.points, keep_others=True).frf
    return out


def budget(s: Study, t: dict, cases: dict) -> None:
    print("1. Error budget (band RMS of F - F_true over the 32 lines / the truth's; rows with >= 5 % of the power)")
    idx = [s.labels.index(c) for c in s.all]
    s.line("exact seat-centre FRFs, noise-free responses, no regularisation",
           invert(t["exact"][:, idx], t["clean"][:, idx]).forces)
    s.line("exact seat-centre FRFs x calibration, operational.uff",
           invert(t["exact"][:, idx] * t["cal"][idx][None, :, None], s.a(s.all)).forces)
    for name, chans in (("44 channels", s.all), ("17 far channels", s.far), ("27 seat channels", s.seat)):
        s.line(f"noise-free truth FRFs, job's virtual points, noise-free responses, {name}",
               invert(s.H(t["vp_plain"], chans), s.a(chans, t["clean"])).forces)
    s.line("  the same, 44 channels, the test's exponential window in the FRFs",
           invert(s.H(t["vp_window"], s.all), s.a(s.all, t["clean"])).forces)
    print("  noise-free truth FRFs, one cause at a time (other truths: each with its own forces):")
    for name, case in cases.items():
        for chan_set, chans in (("44 channels", s.all), ("17 far", s.far)):
            s.line(f"    {name}, {chan_set}", invert(s.H(case["vp_plain"], chans), s.a(chans, case["clean"])).forces,
                   truth=case["F"])
    H, Hv = s.H(s.vp, s.all, variance=s.var)
    s.line("measured FRFs (the job's), noise-free responses x calibration",
           invert(H, s.a(s.all, t["clean"] * t["cal"])).forces)
    r = invert(H, s.a(s.all), method="tsvd", parameter="gcv", H_var=Hv)
    s.line("measured FRFs, operational.uff, tsvd + GCV (the job)", r.forces)
    std = np.sqrt(r.var_from_frf.mean(0)) / np.sqrt(np.mean(np.abs(s.F) ** 2, axis=0))
    _, counted = force_error(r.forces, s.F)
    print("  first-order std from the FRFs' coherence alone, / the truth's RMS:  "
          + "  ".join(f"{row.label} {100 * x:5.1f} %" for row, x in zip(np.array(s.rows)[counted], std[counted],
                                                                          strict=True)))


def rules(s: Study) -> None:
    print("2. Rules from the data alone (measured FRFs, operational.uff)")
    a_all, (H_all, Hv_all) = s.a(s.all), s.H(s.vp, s.all, variance=s.var)
    av_all = s.data.sel([Dof.parse(c) for c in s.all]).variance.reshape(len(s.freq), -1)
    for name, chans in (("17 far channels only", s.far), ("27 seat channels only", s.seat),
                        ("44 channels + the 3 indicators", s.all + s.cfg["indicators"])):
        s.line(name, invert(s.H(s.vp, chans), s.a(chans), method="tsvd").forces)
    for thr in (0.5, 0.2):
        chans = list(s.all)
        while True:
            H, a = s.H(s.vp, chans), s.a(chans)
            F = invert(H, a, method="tsvd").forces
            rel = np.sqrt((np.abs(a - np.einsum("lcr,lr->lc", H, F)) ** 2).mean(0) / (np.abs(a) ** 2).mean(0))
            if rel.max() <= thr:
                break
            chans.pop(int(np.argmax(rel)))
        s.line(f"drop the channel of largest relative residual while > {thr} ({len(chans)} left)", F)
    F = invert(H_all, a_all, method="tsvd").forces
    for _ in range(4):                              # weights 1 / sigma, sigma from the data's and FRFs' variance
        w = 1 / np.sqrt(av_all + np.einsum("lcr,lr->lc", Hv_all, np.abs(F) ** 2))
        F = invert(H_all * w[:, :, None], a_all * w, method="tsvd").forces
    s.line("weighted by the channels' variance (data + FRFs, 4 iterations)", F)
    sub = s.res.inputs.hull_frf.band(s.freq.min() - 1, s.freq.max() + 1)
    cons = {}
    for c in apply_virtual_points(sub, _points(s.res.inputs)).sensor.values():
        cons.update(zip(c.labels, c.channel, strict=True))
    print(f"  seat sensors' rigid-fit consistency per channel: {min(cons.values()):.3f} ... {max(cons.values()):.3f}")
    chans = [c for c in s.all if cons.get(c, 1.0) >= 0.995]
    s.line(f"seat channels of rigid-fit consistency >= 0.995 ({len(chans)} channels)",
           invert(s.H(s.vp, chans), s.a(chans), method="tsvd").forces)
    six = [d for d in s.vp.inputs if d.node in (91, 92, 93)]
    pos = [[d.key for d in six].index(r.key) for r in s.rows]
    s.line("all 18 virtual-point DOFs (forces and moments) as rows",
           invert(s.H(s.vp, s.all, rows=six), a_all, method="tsvd").forces[:, pos])
    vp3 = apply_virtual_points(s.res.inputs.hull_frf, [replace(p, n_dof=3) for p in s.points]).frf
    s.line("translations-only virtual points (n_dof = 3)", invert(s.H(vp3, s.all), a_all, method="tsvd").forces)
    for method, parameter in (("tikhonov", "gcv"), ("tikhonov", "lcurve"), ("tikhonov", 1e-2), ("tikhonov", 3e-2)):
        s.line(f"{method} with {parameter}", invert(H_all, a_all, method=method, parameter=parameter).forces)
    s.line("FRFs smoothed by a local quadratic over +-4 lines (1 Hz each side)",
           invert(smoothed(s, s.all, s.rows), a_all).forces)


def smoothed(s: Study, chans, rows) -> np.ndarray:
    """Measured virtual-point FRFs at the operating lines from a quadratic fit over the 9 lines around each."""
    grid = s.vp.freq
    lines, m = np.searchsorted(grid, s.freq), np.arange(-4, 5)
    W = np.linalg.pinv(np.vander(m.astype(float), 3, increasing=True))[0]
    io, so = s.vp.outputs.locate([Dof.parse(c) for c in chans])
    ii, si = s.vp.inputs.locate(rows)
    D = s.vp.data[:, io][:, :, ii] * so[None, :, None] * si[None, None, :]
    return np.einsum("m,lm...->l...", W, np.stack([D[lines + j] for j in m], 1))


def oracle(s: Study) -> None:
    print("3. Oracle (scored on the truth; a bound on channel selection, not a rule): greedy backward elimination")
    six = [d for d in s.vp.inputs if d.node in (91, 92, 93)]
    for name, rows, smooth in (("7 rows", s.rows, False), ("18 virtual-point DOFs", six, False),
                               ("7 rows, smoothed FRFs", s.rows, True), ("18 DOFs, smoothed FRFs", six, True)):
        pos = [[d.key for d in rows].index(r.key) for r in s.rows]
        H, a = smoothed(s, s.all, rows) if smooth else s.H(s.vp, s.all, rows=rows), s.a(s.all)

        def worst(k, H=H, a=a, pos=pos):
            return s.error(invert(H[:, k], a[:, k]).forces[:, pos]).max()
        keep = list(range(len(s.all)))
        best = (worst(keep), len(keep))
        while len(keep) > len(rows) + 4:
            value, i = min((worst(keep[:i] + keep[i + 1:]), i) for i in range(len(keep)))
            keep.pop(i)
            best = min(best, (value, len(keep)))
        print(f"  {name}: the best subset found keeps {best[1]} of {len(s.all)} channels; worst counted row "
              f"{100 * best[0]:.1f} %")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--oracle", action="store_true", help="also the truth-scored channel subsets (bounds)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    s = Study()
    t = truth_case(s)
    stiff, zero = dict(tr.SEAT, E_pa=tr.SEAT["E_pa"] * 1000), msd.ZERO_ERRORS
    cases = {"seat frames 1000 x stiffer": truth_case(s, seat=stiff),
             "flexible seats, no instrument error": truth_case(s, errors=zero),
             "stiff seats, only the hammer tilts": truth_case(s, seat=stiff, errors=dict(
                 zero, hammer_tilt_deg=lab.ERRORS["hammer_tilt_deg"])),
             "stiff seats, only the impact positions": truth_case(s, seat=stiff, errors=dict(
                 zero, impact_position_mm=lab.ERRORS["impact_position_mm"]))}
    budget(s, t, cases)
    rules(s)
    if args.oracle:
        oracle(s)


if __name__ == "__main__":
    main()
