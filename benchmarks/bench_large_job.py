"""The whole sample job on a hull test of realistic size (issue 20): time and peak memory.

Writes a hull hammer test of about 600 response channels x 60 impacts x
3,200 lines (``hybridfbsm.frf`` HDF5, complex64 data and float32 coherence,
about 1.3 GB) into a temporary folder (or ``--keep DIR``), then runs
``hybridfbsm run`` on a copy of ``sample_data/shaft_hull_job.toml`` whose
``[hull] file`` and ``[uncertainty] coherence_file`` point at it, in a
subprocess.

The test is a modal synthesis of the sample's hull stand-in
(``sample_data/hull_standin.toml``: every mode below 1.5x the top line, the
rest as a residual term) with 1 % noise and its coherence. Its first 49
outputs and 18 inputs are the sample's channels (``hull_channels.csv``:
labels, positions, seat sensors 101..303 and impacts 111..316, hull points
1001..1020), so the sample job's virtual points, connections, sweeps and
test file apply unchanged; the others are triaxial sensors (nodes 2001..)
and radial impacts (nodes 3001..) on the shell. Lines are 0.25 Hz (the
sample test's grid) up to 800 Hz; the job's band is 2..250 Hz.

Prints: the file size; reading the whole file once (h5py ``read_direct`` of
``data`` and ``coherence`` as stored, in this process) against the whole
job and against the part of it that grows with the file (the job's time
minus the sample job's, which runs the same stages on its own 49 x 18 x
1001 hull as HDF5, ``sample_data/hull_measured.h5``, the same measurement
as its UFF with the coherence: the fixed part of interpreter, libraries,
shaft model, uncertainty, figures), target <= 3x. Memory: the data the job needs (the
hull rows and columns it uses, virtual-point channels and the test's hull
channels, over the band's lines, complex128 values and float64 coherence)
against the peak resident memory of the processes that hold hull data,
and the same for the sample job. Each process's peak is the kernel's
high-water mark of its address space, read as it exits (exact, not
sampled). The processes that hold hull data are the main process and the
worker that runs the uncertainty stage's first-order part (it is sent the
hull FRFs; it is the largest worker). The other worker draws figures only:
it is forked before any input is read, and its peak depends on which
figures it happens to draw (about 120 or 210 MB in either job), so it is
printed and left out. Memory ratio = (sum over those two processes of the
job's peak - the sample job's peak, + needed) / needed, target <= 2x. Printed beside it: the hull read's own peak,
measured in this process from the kernel's high-water mark
(``/proc/self/clear_refs``) against the arrays it returns.

    python benchmarks/bench_large_job.py [--small] [--keep DIR [--reuse]] [--repeat N]

Times are the best of ``--repeat`` alternated runs of each job (default 2),
memory the highest; every run's peak is printed.

``--small``: 120 channels x 60 impacts x 1000 lines (0.25..250 Hz) for a
quick check.
"""
from __future__ import annotations

import argparse
import csv
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's package, installed or not
SAMPLE = ROOT / "sample_data"
DF = 0.25                           # Hz, the sample test's line spacing
TIME_TARGET, MEM_TARGET = 3.0, 2.0


def _sample_channels():
    """Outputs and inputs of the sample hull test: (label, node, position, direction, attach)."""
    outs, ins = [], []
    with open(SAMPLE / "hull_channels.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            ch = (r["label"], int(r["node"]), [float(r[k]) for k in "xyz"], [float(r["d" + k]) for k in "xyz"],
                  int(r["attached_to"]))
            if r["role"] == "output":
                outs.append(ch)
            elif r["role"] == "input":
                ins.append(ch)
    return outs, ins


def _layout(H, n_out: int, n_in: int):
    """The sample's channels, then shell sensors (triaxial, nodes 2001..) and radial impacts (nodes 3001..)."""
    import numpy as np

    from hybridfbsm import hull

    outs, ins = _sample_channels()
    zs = hull.node_positions(H.config)
    beam = np.arange(1, len(zs) + 1)
    k = 0
    while len(outs) < n_out:
        b = int(beam[k % len(beam)])
        ang = 2 * np.pi * (0.13 + 0.37 * k)
        r = 0.5 * hull.diameter_at(H.config, zs[b - 1])
        p = [r * np.cos(ang), r * np.sin(ang), float(zs[b - 1])]
        for a, name in enumerate("XYZ"):
            if len(outs) < n_out:
                d = [0.0, 0.0, 0.0]
                d[a] = 1.0
                outs.append((f"{2001 + k}:+{name}", 2001 + k, p, d, b))
        k += 1
    k = 0
    while len(ins) < n_in:
        b = int(beam[(3 * k + 1) % len(beam)])
        r = 0.5 * hull.diameter_at(H.config, zs[b - 1])
        a = k % 4                                 # radial, along +-x or +-y of the hull frame
        axis, sgn = (0, 1.0) if a == 0 else (1, 1.0) if a == 1 else (0, -1.0) if a == 2 else (1, -1.0)
        p = [0.0, 0.0, float(zs[b - 1])]
        p[axis] = sgn * r
        d = [0.0, 0.0, 0.0]
        d[axis] = -sgn                            # hammer pushes inwards
        ins.append((f"{3001 + k}:{'-' if sgn > 0 else '+'}{'XY'[axis]}", 3001 + k, p, d, b))
        k += 1
    return outs, ins


def _rows(H, chans):
    """Channel readings from model DOFs: e . (u_N + theta_N x (p - x_N)), rigid offset from the attach node."""
    import numpy as np

    from hybridfbsm.dofs import Dof
    from hybridfbsm.fe.lumped import offset_transform

    S = np.zeros((len(chans), len(H.dofs)))
    for i, (_, _, p, d, n) in enumerate(chans):
        T = offset_transform(np.asarray(p) - np.asarray(H.nodes[n]))
        idx, _ = H.dofs.locate([Dof(n, a, 1, H.dofs[0].group) for a in range(6)])
        S[i, idx] = np.asarray(d) @ T[:3]
    return S


def _dofs(chans):
    from hybridfbsm.dofs import Dof, DofTable

    return DofTable([Dof(Dof.parse(lab).node, Dof.parse(lab).axis, Dof.parse(lab).sign, "", tuple(p))
                     for lab, _, p, _, _ in chans])


def generate(path: Path, n_out: int, n_in: int, n_lines: int, block: int = 64, seed: int = 0) -> dict:
    """Write the hull test block by block (memory: a few blocks of lines); returns its layout."""
    import numpy as np

    from hybridfbsm import hull
    from hybridfbsm.importers.hdf5 import Writer

    H = hull.build(SAMPLE / "hull_standin.toml")
    outs, ins = _layout(H, n_out, n_in)
    e = H.eigen()
    freq = DF * np.arange(1, n_lines + 1)
    w_r = 2 * np.pi * e.freq_hz
    keep = e.freq_hz <= 1.5 * freq[-1]
    zeta = H.damping.ratios(w_r)
    po, pi = _rows(H, outs) @ e.shapes, _rows(H, ins) @ e.shapes            # (n_out, n_modes), (n_in, n_modes)
    # the modes above the band as a residual flexibility (accelerance -w^2 R)
    hi = ~keep
    R = (po[:, hi] / w_r[hi] ** 2) @ pi[:, hi].T
    po_k, pi_k, w_k, z_k = po[:, keep], pi[:, keep].T.copy(), w_r[keep], zeta[keep]
    rng = np.random.default_rng(seed)
    noise = None
    with Writer(path, freq, _dofs(outs), _dofs(ins), "accelerance", dtype="complex64", coherence=True,
                source="bench_large_job: modal synthesis of hull_standin.toml, 1 % noise") as wr:
        for s in range(0, n_lines, block):
            w = 2 * np.pi * freq[s:s + block]
            g = -w[:, None] ** 2 / (w_k[None] ** 2 - w[:, None] ** 2 + 2j * z_k[None] * w_k[None] * w[:, None])
            A = (po_k[None] * g[:, None, :]) @ pi_k                         # (nb, n_out, n_in)
            A -= (w ** 2)[:, None, None] * R[None]
            if noise is None:                                               # 1 % of each channel's RMS
                noise = 0.01 * np.sqrt(np.mean(np.abs(A) ** 2, axis=(0, 2)))[None, :, None]
            A += noise * (rng.standard_normal(A.shape) + 1j * rng.standard_normal(A.shape)) / np.sqrt(2 * 5)
            a2 = np.abs(A) ** 2
            wr.write(s, A.astype(np.complex64), np.round(a2 / (a2 + noise ** 2), 4).astype(np.float32))
    return {"outputs": outs, "inputs": ins, "freq": freq}


def read_once(path: Path) -> tuple[float, int]:
    """Seconds to read every value of the file (data and coherence as stored); bytes read."""
    import h5py
    import numpy as np

    t0 = time.perf_counter()
    n = 0
    with h5py.File(path, "r") as f:
        for name in ("data", "coherence"):
            ds = f[name]
            buf = np.empty(ds.shape, ds.dtype)
            ds.read_direct(buf)
            n += buf.nbytes
            del buf
    return time.perf_counter() - t0, n


def _status_kb(key: str) -> int:
    """A ``/proc/self/status`` field in kB (``VmRSS``, ``VmHWM``)."""
    with open("/proc/self/status") as fh:
        return next(int(ln.split()[1]) for ln in fh if ln.startswith(key + ":"))


def read_peak(job: Path) -> tuple[float, int, float]:
    """The job's hull read (``pipeline.job_hull.read_hull``) in this process: seconds, bytes of the arrays it
    returns (values and coherence) and the peak resident memory it added (bytes, the kernel's high-water
    mark reset just before the read)."""
    import gc

    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.job_hull import read_hull

    j = load_job(job)
    path = j.file("hull", "file")
    read_hull(j, path)                           # imports and HDF5 library set-up out of the figure
    gc.collect()
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")                            # VmHWM := VmRSS
    rss0, t0 = _status_kb("VmRSS"), time.perf_counter()
    frf = read_hull(j, path)
    dt = time.perf_counter() - t0
    held = frf.data.nbytes + (0 if frf.coherence is None else frf.coherence.nbytes)
    return dt, held, (_status_kb("VmHWM") - rss0) * 1024.0


def _job_text(hull_file: Path) -> str:
    """The sample job with its files as absolute paths, the hull (and coherence) file replaced."""
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    text = text.replace('file = "hull_measured.uff"', f'file = "{hull_file}"')
    text = text.replace('coherence_file = "hull_measured.h5"', f'coherence_file = "{hull_file}"')
    for name in ("propeller_shaft.toml", "assembly_test.uff", "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{SAMPLE / name}"')
    return text


def _tree_hwm(pid: int, peaks: dict) -> None:
    """Raise ``peaks[p]`` to the peak resident memory (VmHWM, kB) of a process and each of its descendants.

    The kernel's high-water mark only grows, so a late sample misses only what a process gained after it.
    """
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d))
    todo = [pid]
    while todo:
        p = todo.pop()
        todo += kids.get(p, [])
        try:
            with open(f"/proc/{p}/status") as fh:
                hwm = next(int(ln.split()[1]) for ln in fh if ln.startswith("VmHWM:"))
        except (OSError, StopIteration):
            continue
        peaks[p] = max(peaks.get(p, 0), hwm)


#: runs ``hybridfbsm run`` as ``python -m`` does and appends to the file named by argv[1] one line
#: "pid peak_kB" per process of the tree as it ends: the peak resident memory of its own address space
#: (VmHWM) read at exit (atexit in the main process; os._exit in forked workers, which is how
#: multiprocessing ends them). wait4's ru_maxrss would not do: at exec the kernel carries the parent's
#: high-water mark into it, here the bench's own.
_LAUNCH = """
import atexit, os, runpy, sys
out = sys.argv.pop(1)
def record():
    with open('/proc/self/status') as fh:
        hwm = next(int(ln.split()[1]) for ln in fh if ln.startswith('VmHWM:'))
    with open(out, 'a') as fh:
        fh.write(f'{os.getpid()} {hwm}\\n')
_exit = os._exit
def recorded_exit(code):
    record()
    _exit(code)
os.register_at_fork(after_in_child=lambda: setattr(os, '_exit', recorded_exit))
atexit.register(record)
sys.argv[0] = 'hybridfbsm'
runpy.run_module('hybridfbsm', run_name='__main__', alter_sys=True)
"""


def run_job(job: Path, out: Path) -> tuple[float, list, str]:
    """Wall seconds, the peak resident memory of each process of its tree (bytes, main process first; as
    each recorded it at exit, else sampled every 0.05 s) and stderr of
    ``hybridfbsm run JOB --out OUT`` in a child process."""
    import threading

    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    peak_file = out.parent / f".{out.name}.peak"
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-c", _LAUNCH, str(peak_file), "run", str(job), "--out", str(out)],
                         cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peaks: dict[int, int] = {}

    def sample():
        while p.poll() is None:
            _tree_hwm(p.pid, peaks)
            time.sleep(0.05)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    err = p.stderr.read()
    p.wait()
    dt = time.perf_counter() - t0
    if p.returncode:
        raise SystemExit(f"{job}: the job failed (exit {p.returncode}):\n{err[-3000:]}")
    th.join()
    exact = {int(a): int(b) for a, b in (ln.split() for ln in peak_file.read_text().splitlines())}
    peak_file.unlink()
    if p.pid not in exact:
        raise SystemExit(f"{job}: the job's process recorded no peak memory at exit")
    peaks.update(exact)
    main = peaks.pop(p.pid)
    return dt, [1024.0 * main] + [1024.0 * v for v in sorted(peaks.values(), reverse=True)], err


def needed_bytes(hull_file: Path, job: Path) -> tuple[int, str]:
    """Bytes of the hull rows x columns x band lines the job uses (complex128 + float64 coherence)."""
    import numpy as np

    from hybridfbsm import importers
    from hybridfbsm.pipeline.job import load_job

    j = load_job(job)
    h = j.table("hull")
    nodes_o = {n for vp in h["virtual_points"] for n in vp["sensors"]}
    nodes_i = {n for vp in h["virtual_points"] for n in vp["impacts"]}
    s = importers.summary(hull_file)
    test = importers.summary(j.file("test", "frf"))
    lo, hi = j.table("test")["hull_nodes"]
    test_nodes = {int(x.split(":")[0]) for x in test["outputs"] if lo <= int(x.split(":")[0]) <= hi}
    rows = [x for x in s["outputs"] if int(x.split(":")[0]) in nodes_o | test_nodes]
    cols = [x for x in s["inputs"] if int(x.split(":")[0]) in nodes_i]
    import h5py

    with h5py.File(hull_file, "r") as f:
        freq = f["freq_hz"][()]
    band = j.table("band")
    n_f = int(np.count_nonzero((freq >= band["f_min"] - 1e-9) & (freq <= band["f_max"] + 1e-9)))
    return n_f * len(rows) * len(cols) * 24, f"{len(rows)} rows x {len(cols)} columns x {n_f} lines"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--small", action="store_true", help="120 channels x 60 impacts x 1000 lines (quick check)")
    p.add_argument("--keep", default=None, help="folder for the test file, job and report (kept); default temporary")
    p.add_argument("--reuse", action="store_true", help="with --keep: reuse an existing test file")
    p.add_argument("--repeat", type=int, default=2, help="runs of each job, alternated (best time, highest memory)")
    args = p.parse_args()
    n_out, n_in, n_lines = (120, 60, 1000) if args.small else (600, 60, 3200)
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_large_"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        h5 = folder / "hull_large.h5"
        if not (args.reuse and h5.is_file()):
            t0 = time.perf_counter()
            generate(h5, n_out, n_in, n_lines)
            print(f"generated {n_out} outputs x {n_in} inputs x {n_lines} lines in {time.perf_counter() - t0:.1f} s "
                  f"(peak RSS of this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB)")
        size = h5.stat().st_size
        job = folder / "large_job.toml"
        job.write_text(_job_text(h5))
        small = folder / "sample_job.toml"      # the same job on the sample's own hull, as HDF5 too
        small.write_text(_job_text(SAMPLE / "hull_measured.h5"))
        t_read, n_read = read_once(h5)
        t_read = min(t_read, read_once(h5)[0])          # both from the page cache
        runs = {"job": [], "sample": []}
        for _ in range(args.repeat):           # alternated, best of each: the machine is shared
            runs["job"].append(run_job(job, folder / "report"))
            runs["sample"].append(run_job(small, folder / "report_sample"))
        t_job, t_small = (min(r[0] for r in runs[k]) for k in ("job", "sample"))
        # main process and largest worker: the two that hold hull data (highest over the runs)
        held_job, held_small = (sum(max(r[1][i] for r in runs[k]) for i in (0, 1)) for k in ("job", "sample"))
        err = min(runs["job"])[2]
        need, what = needed_bytes(h5, job)
        mb = 1 / 2 ** 20
        print(f"file: {h5.name}, {size * mb:.0f} MB ({n_out} x {n_in} x {n_lines}, complex64 + float32 coherence)")
        print(f"read once (h5py, whole file, {n_read * mb:.0f} MB): {t_read:.2f} s")
        print(f"whole job: {t_job:.1f} s = {t_job / t_read:.1f}x the read; the sample job (same stages, 49 x 18 x "
              f"1001 HDF5 hull): {t_small:.1f} s; the part that grows with the file: {t_job - t_small:.1f} s = "
              f"{(t_job - t_small) / t_read:.1f}x the read (target <= {TIME_TARGET:g}x)")
        for k in ("job", "sample"):
            print(f"peak resident memory of the {k}, each run: main process + largest worker (+ figure worker): "
                  + "; ".join(" + ".join(f"{v * mb:.1f}" for v in r[1][:2]) + " (+ " + " + ".join(
                      f"{v * mb:.1f}" for v in r[1][2:]) + ") MB" for r in runs[k]))
        print(f"data the job needs: {what} = {need * mb:.1f} MB (complex128 + float64 coherence)")
        ratio = (held_job - held_small + need) / need
        print(f"memory ratio (main + largest worker: job's peaks - sample job's peaks + needed) / needed: {ratio:.2f}x "
              f"(target <= {MEM_TARGET:g}x)")
        t_r, held, added = read_peak(job)
        print(f"the hull read alone (this process, {t_r:.2f} s): returns {held * mb:.1f} MB, peak added "
              f"{added * mb:.1f} MB = {added / held:.2f}x what it returns")
        stages = [ln for ln in err.splitlines() if " s" in ln][-20:]
        if stages:
            print("job progress lines:\n  " + "\n  ".join(stages))
    finally:
        if not args.keep:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
