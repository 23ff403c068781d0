"""UFF 2414 (analysis data) and 82 (trace lines), read through pyuff.

Files are written by pyuff itself (``pyuff.UFF(...).write_sets``) and read back
through hybridfbsm (round trip); broken copies must give one-line errors that
name the file and the record. The real TestLab and ARTeMIS files supply real
82 records, checked against their own dataset-15 nodes.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import pyuff

from hybridfbsm import importers
from hybridfbsm.errors import FormatError
from hybridfbsm.importers import uff

QUIRKS = Path(__file__).resolve().parent / "data" / "real" / "pyuff-quirks"
RNG = np.random.default_rng(2414)
NODES = np.array([3, 7, 11, 20])
FREQS = [12.5, 10.0, 40.0]  # deliberately not in order


def _frf_record(k: int, f_hz: float, values: np.ndarray) -> dict:
    """A pyuff 2414 frequency-response record: 3 complex values (x, y, z) per node, single precision."""
    return pyuff.prepare_2414(
        analysis_dataset_label=k, analysis_dataset_name=f"harmonic {f_hz} Hz", dataset_location=1,
        id1="shaft model", id2="run 1", id3="NONE", id4="load case 1", id5="NONE", model_type=1, analysis_type=5,
        data_characteristic=2, result_type=8, data_type=5, number_of_data_values_for_the_data_component=3,
        design_set_id=1, iteration_number=0, solution_set_id=1, boundary_condition=0, load_set=1, mode_number=0,
        time_step_number=0, frequency_number=k, creation_option=0, number_retained=0, time=0.0, frequency=f_hz,
        eigenvalue=0.0, modal_mass=0.0, viscous_damping=0.0, hysteretic_damping=0.0, real_part_eigenvalue=0.0,
        imaginary_part_eigenvalue=0.0, real_part_of_modal_A_or_modal_mass=0.0,
        imaginary_part_of_modal_A_or_modal_mass=0.0, real_part_of_modal_B_or_modal_mass=0.0,
        imaginary_part_of_modal_B_or_modal_mass=0.0, node_nums=NODES, x=values[:, 0], y=values[:, 1],
        z=values[:, 2])


def _static_record(values: np.ndarray) -> dict:
    """A pyuff 2414 static record: a real 3-DOF displacement per node (general layout)."""
    return pyuff.prepare_2414(
        analysis_dataset_label=9, analysis_dataset_name="gravity", dataset_location=1, id1="shaft model",
        id2="NONE", id3="NONE", id4="NONE", id5="NONE", model_type=1, analysis_type=1, data_characteristic=2,
        result_type=8, data_type=2, number_of_data_values_for_the_data_component=3, node_nums=NODES,
        d=values) | {"data_at_node": list(values)}


@pytest.fixture(scope="module")
def harmonic(tmp_path_factory):
    path = tmp_path_factory.mktemp("uff") / "harmonic.uff"
    vals = {f: RNG.normal(size=(4, 3)) + 1j * RNG.normal(size=(4, 3)) for f in FREQS}
    pyuff.UFF(str(path)).write_sets([_frf_record(k + 1, f, vals[f]) for k, f in enumerate(FREQS)],
                                    mode="overwrite")
    return path, vals


def test_2414_frequency_response_round_trip(harmonic):
    path, vals = harmonic
    recs = importers.read_analysis(path)
    assert [r.record for r in recs] == [1, 2, 3] and [r.frequency_hz for r in recs] == FREQS
    r = recs[0]
    assert r.analysis_type == "frequency response" and r.result_type == "displacement"
    assert r.components == ("+X", "+Y", "+Z") and r.units == "unknown" and r.id_lines[0] == "shaft model"
    np.testing.assert_array_equal(r.nodes, NODES)
    for rec in recs:  # the file holds 5 significant digits (%13.5e)
        np.testing.assert_allclose(rec.values, vals[rec.frequency_hz], rtol=1e-4, atol=1e-5)
        ref = pyuff.UFF(str(path)).read_sets(rec.record - 1)  # pyuff's own read of the same record
        np.testing.assert_array_equal(rec.values[:, 1], ref["y"])


def test_2414_stacked_frequency_first(harmonic):
    path, vals = harmonic
    resp = importers.frequency_response(path)
    np.testing.assert_array_equal(resp.freq_hz, sorted(FREQS))
    assert resp.records == (2, 1, 3) and resp.data.shape == (3, 12) and resp.data.dtype == np.complex128
    assert resp.dofs.labels[:4] == ["3:+X", "3:+Y", "3:+Z", "7:+X"]
    np.testing.assert_allclose(resp.data[2, 3:6], vals[40.0][1], rtol=1e-4, atol=1e-5)  # node 7 at 40 Hz


def test_2414_static_real_data(tmp_path):
    path = tmp_path / "static.uff"
    vals = RNG.normal(size=(4, 3))
    pyuff.UFF(str(path)).write_sets(_static_record(vals), mode="overwrite")
    (rec,) = importers.read_analysis(path)
    assert rec.analysis_type == "static" and rec.frequency_hz is None and rec.values.dtype == np.float64
    np.testing.assert_allclose(rec.values, vals, rtol=1e-4, atol=1e-5)
    with pytest.raises(FormatError, match="none of analysis type 5"):
        importers.frequency_response(path)


def _one_line(exc: pytest.ExceptionInfo, path: Path, record: int) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg and f"record {record} (dataset " in msg
    return msg


def test_2414_missing_value_is_a_one_line_error(harmonic, tmp_path):
    src, _ = harmonic
    lines = src.read_text().splitlines(keepends=True)
    # record 2's third node data line loses its last number (pyuff alone would shift the layout silently)
    starts = [i for i, ln in enumerate(lines) if ln.strip() == "2414"]
    k = starts[1] + 14 + 2 * 2 + 1
    lines[k] = lines[k][:-14] + "\n"
    bad = tmp_path / "broken.uff"
    bad.write_text("".join(lines))
    with pytest.raises(FormatError, match="not a whole number of nodes") as exc:
        importers.read_analysis(bad)
    _one_line(exc, bad, 2)


def test_2414_unsupported_layouts_are_refused(harmonic, tmp_path):
    src, _ = harmonic
    text = src.read_text()
    double = tmp_path / "double.uff"  # data type 6 (double complex): pyuff does not read it
    double.write_text(text.replace(f"{5:10d}{3:10d}\n", f"{6:10d}{3:10d}\n", 1))
    with pytest.raises(FormatError, match="data type 6") as exc:
        importers.read_analysis(double)
    _one_line(exc, double, 1)
    elements = tmp_path / "elements.uff"  # dataset location 2: data on elements
    lines = text.splitlines(keepends=True)
    lines[4] = f"{2:10d}\n"
    elements.write_text("".join(lines))
    with pytest.raises(FormatError, match="data on elements") as exc:
        importers.read_analysis(elements)
    _one_line(exc, elements, 1)


def test_2414_absent_names_what_the_file_has():
    with pytest.raises(FormatError, match=r"no dataset 2414 .*15, 82, 2412"):
        importers.read_analysis(QUIRKS / "Artemis_geometry_RPBC_setup_05.uff")


# ------------------------------------------------------------------------ 82
def test_82_round_trip(tmp_path):
    path = tmp_path / "traces.uff"
    lines = [np.array([1, 2, 3, 4, 1]), np.array([0, 5, 6, 0, 7, 8, 9, 10, 11, 12])]
    pyuff.UFF(str(path)).write_sets([pyuff.prepare_82(trace_num=k + 1, color=k + 3, id=f"line {k + 1}", nodes=n)
                                     for k, n in enumerate(lines)], mode="overwrite")
    a, b = importers.read_traces(path)
    assert (a.record, a.number, a.color, a.label, a.nodes) == (1, 1, 3, "line 1", (1, 2, 3, 4, 1))
    assert b.nodes == tuple(lines[1]) and b.record == 2
    assert a.segments() == [(1, 2), (2, 3), (3, 4), (4, 1)]
    assert b.segments() == [(5, 6), (7, 8), (8, 9), (9, 10), (10, 11), (11, 12)]


def test_82_short_node_list_is_a_one_line_error(tmp_path):
    path = tmp_path / "traces.uff"
    pyuff.UFF(str(path)).write_sets(pyuff.prepare_82(trace_num=4, id="hull", nodes=np.arange(1, 12)),
                                    mode="overwrite")
    lines = path.read_text().splitlines(keepends=True)
    bad = tmp_path / "short.uff"
    bad.write_text("".join(ln for ln in lines if not ln.startswith(f"{9:10d}")))  # drop the 2nd node line
    with pytest.raises(FormatError, match="promises 11 nodes but 8 follow") as exc:
        importers.read_traces(bad)
    _one_line(exc, bad, 1)
    bad.write_text(path.read_text().replace(f"{10:10d}", "       1.5", 1))
    with pytest.raises(FormatError, match="whole numbers, found 1.5") as exc:
        importers.read_traces(bad)
    _one_line(exc, bad, 1)


@pytest.mark.parametrize("name,n_lines", [("TestLab_161_164_18_15_82.uff", 3),
                                          ("Artemis_geometry_RPBC_setup_05.uff", 2)])
def test_82_real_files_draw_between_their_own_nodes(name, n_lines):
    path = QUIRKS / name
    traces = importers.read_traces(path)
    assert len(traces) == n_lines
    geo = uff.read_geometry(path)  # our dataset-15 reader, independent of pyuff's 82 reader
    used = {n for t in traces for seg in t.segments() for n in seg}
    assert used and used <= set(geo.nodes)


def test_82_real_testlab_values():
    first = importers.read_traces(QUIRKS / "TestLab_161_164_18_15_82.uff")[0]
    assert (first.record, first.number, first.label) == (5, 1, "Massif")
    assert first.nodes == (2, 5, 6, 3, 4, 1, 2, 3, 0)  # 9 nodes declared, then zero padding
    assert first.segments()[:2] == [(2, 5), (5, 6)]


def test_cli_style_error_has_no_traceback(tmp_path):
    path = tmp_path / "t.uff"
    pyuff.UFF(str(path)).write_sets(pyuff.prepare_82(trace_num=1, id="x", nodes=np.arange(1, 4)), mode="overwrite")
    path.write_text(path.read_text().replace(f"{2:10d}", f"{-2:10d}", 1))
    code = ("import sys\nfrom hybridfbsm import importers\nfrom hybridfbsm.errors import FormatError\ntry:\n"
            f"    importers.read_traces({str(path)!r})\nexcept FormatError as e:\n    print(e); sys.exit(2)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr == "" and len(r.stdout.splitlines()) == 1
    assert "negative node number -2" in r.stdout and "record 1 (dataset 82)" in r.stdout
