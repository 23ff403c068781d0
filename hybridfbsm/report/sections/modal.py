"""Report section of the modes and correlation stages: identified modes, their pairing, MAC."""
from __future__ import annotations

from ... import plots
from ...pipeline.result import JobResult
from ..document import Report


def pairing_text(n_test: int, errors, subspace_macs, unpaired: list[str]) -> str:
    """The sentence on the mode pairing; without any pair it says so (no NaN error is printed).

    Parameters
    ----------
    n_test : int
        Number of identified test modes.
    errors : array of float
        |frequency error| (%) of each pair.
    subspace_macs : array of float
        Subspace MAC of each pair.
    unpaired : list of str
        Tags of the test modes left unpaired.
    """
    rest = f"; unpaired: {', '.join(unpaired)}." if unpaired else "."
    if not len(errors):
        return (f"No mode was paired: none of the {n_test} identified test modes pairs with an identified predicted "
                f"mode, so there is no frequency error to report (check the test file and the prediction){rest}")
    return (f"{len(errors)} of {n_test} identified test modes pair with an identified predicted mode; largest "
            f"|frequency error| {max(errors):.2f} %, smallest subspace MAC {min(subspace_macs):.3f}{rest}")


def _modal_section(rep: Report, res: JobResult):
    cor, modes = res.correlation, res.modes
    if modes is None:
        return
    rep.heading("Identified modes: test against prediction")
    rep.text(f"Modes identified (pLSCF, automatic selection, LSFD; docs/modal_id.md) in {modes.band[0]:g}-"
             f"{modes.band[1]:g} Hz from the test FRFs (T<k>, {modes.weighting} weighting) and from the predicted "
             f"FRFs at the test's outputs (P<k>), with references "
             f"{', '.join(d.label for d in modes.predicted.inputs)}.", "note")
    for which, est, who in (("test", modes.test, "test FRFs"), ("predicted", modes.predicted, "predicted FRFs")):
        rep.figure(f"stabilisation_{which}", plots.plot_stabilisation, "Poles per model order, by stability "
                   "label; selected modes as vertical lines.", est.diagram, title=f"Stabilisation diagram: {who}")
    table = modes.to_frame()
    rep.table("identified_modes", table, "Identified modes: frequency, damping ratio, MPC (1 = real mode), MPD; "
              "found_by: the automatic selection, or a peak without a mode looked at again (docs/modal_id.md)")
    weak = [(who, w) for who, est in (("test", modes.test), ("prediction", modes.predicted))
            for w in est.extra.get("weak_poles", [])]
    if weak:
        rep.text("Weak poles set aside (not modes): " + "; ".join(
            f"{who} {w['frequency_hz']:.2f} Hz ({w['reason']})" for who, w in weak) + ".", "note")
    if cor.note:
        rep.text(cor.note, "warn")
    if cor.mode_pairs is None:
        return
    pairs = cor.to_frame()
    rep.table("paired_modes", pairs, "Identified test modes paired one-to-one with identified predicted modes "
              "within the frequency window, over the whole band (the most pairs, then the best shapes); "
              "subspace_mac is the shape score a pair was admitted with: the MAC for isolated modes, for close "
              "modes (within the [modal] close gap) cos^2 of the angle to the other side's close-mode span; mac is "
              "the single-vector MAC")
    rep.figure("mac", plots.plot_mac, "", cor.mac, *cor.mac_labels(), title="MAC: identified test vs predicted modes")
    rows, cols = cor.mac_labels()
    rep.figure("automac_test", plots.plot_mac, "", cor.automac_test, rows, rows, title="AutoMAC: test modes")
    rep.figure("automac_predicted", plots.plot_mac, "", cor.automac_predicted, cols, cols,
               title="AutoMAC: predicted modes")
    err = cor.errors()
    unpaired = [t for t in modes.test_tags if t not in set(pairs["tag"])]
    rep.text(pairing_text(modes.test.n_modes, err, pairs["subspace_mac"].to_numpy(float), unpaired),
             "warn" if unpaired else "")
    if cor.unpaired:
        import pandas as pd

        rep.table("unpaired_modes", pd.DataFrame(cor.unpaired), "Identified modes left unpaired and why: no "
                  "partner in the frequency window, MAC below threshold (the shapes say another mode), or claimed "
                  "by a closer partner (the candidate went to another mode)")
    files = cor.file_frame()
    if files is not None:
        rep.table("modal_file_vs_test", files, "Modes of the job's modal file (F<k>) paired with the identified "
                  "test modes (T<k>)")
