"""Helpers the report sections share: axis labels, file-name-safe labels, the outputs shown per input."""
from __future__ import annotations


def _ylabel(frf) -> str:
    return f"|H| ({frf.unit_label})"


def _file_label(label: str) -> str:
    return label.replace(":", "_").replace("+", "p").replace("-", "m").replace(" ", "_")

def _show_outputs(test, test_outputs, d_in) -> list[str]:
    """Collocated output and the middle hull output, when present.

    ``test_outputs`` are the global DOFs of ``test.outputs`` (same order);
    their group says which channels are on the hull.
    """
    labels = test.outputs.labels
    picks = [d_in.label] if d_in.label in labels else []
    hull = [d.label for d, g in zip(test.outputs, test_outputs, strict=True) if g.group == "hull"]
    if hull:
        picks.append(hull[len(hull) // 2])
    return picks
