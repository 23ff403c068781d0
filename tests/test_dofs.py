import numpy as np
import pytest

from hybridfbsm import Dof, DofMismatchError, DofTable, dof_list


@pytest.mark.parametrize("label,node,axis,sign", [("101:+X", 101, 0, 1), ("7:-RZ", 7, 5, -1),
                                                   ("0:Y", 0, 1, 1), ("-3:-z", -3, 2, -1)])
def test_parse_and_render(label, node, axis, sign):
    d = Dof.parse(label)
    assert (d.node, d.axis, d.sign) == (node, axis, sign)
    assert Dof.parse(d.label) == d


def test_uff_codes_round_trip():
    for code in (1, -1, 2, -3, 4, 5, -6):
        assert Dof.from_uff(12, code).uff_code == code
    with pytest.raises(DofMismatchError, match="direction code 0"):
        Dof.from_uff(12, 0)


def test_bad_label_names_the_label():
    with pytest.raises(DofMismatchError, match="'101:Q'"):
        Dof.parse("101:Q")


def test_locate_applies_sign_flip_and_groups():
    t = DofTable(["hull/1:+X", "hull/2:-Y", "shaft/1:+X"])
    idx, sign = t.locate(["hull/2:+Y", "shaft/1:-X"])
    assert idx.tolist() == [1, 2] and sign.tolist() == [-1.0, -1.0]
    with pytest.raises(DofMismatchError, match="ambiguous"):
        t.locate(["1:+X"])
    assert t.locate(["2:-Y"])[0].tolist() == [1]


def test_duplicate_dof_refused():
    with pytest.raises(DofMismatchError, match="appears twice"):
        DofTable(["1:+X", "1:-X"])


def test_match_coordinates_within_tolerance():
    t = DofTable([Dof(1, 0, coord=(0, 0, 0)), Dof(2, 0, coord=(1, 0, 0)), Dof(3, 0, coord=(2, 0, 0))])
    assert t.match_coordinates(np.array([[1.01, 0, 0], [1.99, 0.0, 0]]), tol=0.05).tolist() == [1, 2]
    with pytest.raises(DofMismatchError, match="no node within"):
        t.match_coordinates(np.array([[0.5, 0, 0]]), tol=0.05)


def test_dof_list_order():
    assert dof_list([1, 2], "X RZ").labels == ["1:+X", "1:+RZ", "2:+X", "2:+RZ"]
