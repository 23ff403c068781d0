"""The report's mode-pairing sentence: with no pair it says so, never a NaN error (new-user trial item 4)."""
from __future__ import annotations

import numpy as np

from hybridfbsm.report.sections.modal import pairing_text


def test_no_pair_says_so_without_nan():
    text = pairing_text(29, np.array([]), np.array([]), [f"T{k}" for k in range(1, 30)])
    assert "nan" not in text.lower()
    assert text.startswith("No mode was paired: none of the 29 identified test modes") and "T29." in text


def test_pairs_give_the_worst_error_and_mac():
    text = pairing_text(13, np.array([0.5, 1.72, 0.1]), np.array([0.99, 0.91, 0.95]), [])
    assert text == ("3 of 13 identified test modes pair with an identified predicted mode; largest |frequency "
                    "error| 1.72 %, smallest subspace MAC 0.910.")
