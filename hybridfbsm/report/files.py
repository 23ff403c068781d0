"""The report folder on disk: the target check, the manifest, and the swap of a finished report into place.

A report is written whole to a temporary folder beside the target, then
swapped in (:func:`_swap`); the manifest (:data:`MANIFEST`) lists what a
report wrote, so that a later run replaces only its own files.
"""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

from ..pools import sigint_blocked

#: the file in a report folder listing what the report wrote (relative paths and SHA-256)
MANIFEST = ".hybridfbsm-manifest.json"


def check_target(out_dir, protect=(), writable: bool = False, keep_extra: bool = False) -> Path:
    """The report folder, checked before any work is done.

    A report may replace only what an earlier report wrote: the files listed,
    with their SHA-256, in its manifest (:data:`MANIFEST`). An existing file,
    a folder without a manifest that is not empty, any file or folder not in
    the manifest (also inside ``figures/`` and ``tables/``), a listed file
    changed since, and a folder that holds one of the ``protect`` paths (the
    job's inputs) are refused. With ``writable``, the folder's parent must
    accept a new folder (tried, then removed). With ``keep_extra`` (the check
    made just before writing, after the one made before computing), an
    earlier report that holds files it did not write, or changed files, is
    accepted: the replacement keeps those in ``NAME.kept`` (:func:`_swap`).

    Raises
    ------
    ConfigError
        The target is unsafe to replace or cannot be written; the message
        names the first file at fault.
    """
    from ..errors import ConfigError

    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: exists and is not a folder; choose another report folder (--out)")
    for p in protect:
        p = Path(p).resolve()
        if out == p or out in p.parents:
            raise ConfigError(f"{out}: the report folder would hold the input {p}; choose another (--out)")
    if out.is_dir():
        _check_manifest(out, keep_extra)
    if writable:
        _check_writable(out)
    return out


def _refuse_extra(out: Path, found: list, listed: dict):
    """Refuse a report folder holding a file its manifest does not list, or a listed file changed since."""
    from ..errors import ConfigError

    folders = {Path(r).parent.as_posix() for r in listed} | {"figures", "tables"}
    for p in found:
        rel = p.relative_to(out).as_posix()
        if p.is_dir() and rel in folders:
            continue
        if rel not in listed or not p.is_file():
            raise ConfigError(f"{out}: {rel!r} was not written by the report; move it away or choose another "
                              "report folder (--out)")
        if _sha256(p) != listed[rel]:
            raise ConfigError(f"{out}: {rel!r} was changed since the report wrote it; move it away or choose "
                              "another report folder (--out)")


def _check_manifest(out: Path, keep_extra: bool = False):
    """Refuse a folder holding anything its report's manifest does not list (or a listed file changed).

    With ``keep_extra`` only a folder that is not a report is refused (and undeletable folders).
    """
    from ..errors import ConfigError

    found = sorted(p for p in out.rglob("*") if p.name != MANIFEST or p.parent != out)
    if not found and not (out / MANIFEST).exists():
        if not os.access(out, os.W_OK | os.X_OK):  # made read-only on purpose: not ours to replace
            raise ConfigError(f"{out}: the folder is not writable; make it writable or choose another report "
                              "folder (--out)")
        return  # an empty folder
    listed = _read_manifest(out)
    if listed is None:
        raise ConfigError(f"{out}: the folder exists and is not a hybridfbsm report (it holds "
                          f"{found[0].relative_to(out).as_posix()!r} and no {MANIFEST}); choose another report "
                          "folder (--out)")
    if not keep_extra:
        _refuse_extra(out, found, listed)
    for d in [out] + [p for p in found if p.is_dir()]:  # the earlier report's files must be deletable
        if not os.access(d, os.W_OK | os.X_OK):
            rel = d.relative_to(out).as_posix()
            raise ConfigError(f"{out}: the earlier report cannot be replaced: its folder {rel!r} is not writable, so "
                              "its files cannot be deleted; make it writable or choose another report folder (--out)")


def _read_manifest(out: Path) -> dict | None:
    """Relative path -> SHA-256 of the manifest in ``out``; None without a readable manifest."""
    try:
        files = json.loads((out / MANIFEST).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not isinstance(files, dict) or not all(isinstance(v, str) for v in files.values()):
        return None
    return files


def _check_writable(out: Path):
    """A folder can be made beside ``out`` (in its nearest existing ancestor)."""
    from ..errors import ConfigError

    base = out.parent
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise ConfigError(f"{out}: cannot be made, {base} is a file and not a folder; choose another report "
                          "folder (--out)")
    try:
        Path(tempfile.mkdtemp(prefix=f".{out.name}.probe.", dir=base)).rmdir()
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write in {base} ({exc.strerror or exc}); choose another report "
                          "folder (--out)") from None


def _sha256(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()



def _swap(tmp: Path, out: Path):
    """Put the new report ``tmp`` in place of the earlier report ``out``, losing nothing else.

    The earlier folder is renamed aside (atomic: nothing can be added to it
    under its name from then on), the new one renamed in, and from the
    earlier one only the files its manifest lists, unchanged, are deleted.
    Anything else (a file put there while this report was drawn, a listed
    file changed, a file that cannot be deleted) is kept in a visible folder
    beside it, ``NAME.kept`` (or ``NAME.kept-2`` ...), and a
    :class:`~hybridfbsm.errors.KeptFilesWarning` says where.
    """
    import secrets
    import warnings

    from ..errors import KeptFilesWarning

    aside = out.with_name(f".{out.name}.old-{secrets.token_hex(4)}")
    with sigint_blocked():  # a Ctrl-C between the two renames would leave no report under its name
        out.rename(aside)
        try:
            tmp.rename(out)
        except BaseException:
            aside.rename(out)
            raise
    left = _delete_listed(aside)
    if not left:
        return
    keep = out.with_name(f"{out.name}.kept")
    n = 1
    while keep.exists() or keep.is_symlink():
        n += 1
        keep = out.with_name(f"{out.name}.kept-{n}")
    aside.rename(keep)
    rel, why = left[0]
    more = f" and {len(left) - 1} more" if len(left) > 1 else ""
    warnings.warn(f"{out}: the earlier report folder held {rel!r} ({why}){more}; kept in {keep}", KeptFilesWarning,
                  stacklevel=3)


def _delete_listed(folder: Path) -> list[tuple[str, str]]:
    """Delete from ``folder`` the files its manifest lists (unchanged), its manifest and its empty report folders.

    Returns ``(relative path, why kept)`` of everything left; ``folder``
    itself is removed when nothing is left.
    """
    listed = _read_manifest(folder) or {}
    ours = {Path(r).parent.as_posix() for r in listed} | {"figures", "tables"}
    left = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if rel == MANIFEST or p.is_dir() and not p.is_symlink() and rel in ours:
            continue
        if rel not in listed or not p.is_file():
            left.append((rel, "not written by the report"))
        elif _sha256(p) != listed[rel]:
            left.append((rel, "changed since the report wrote it"))
        else:
            try:
                p.unlink()
            except OSError as exc:
                left.append((rel, f"cannot be deleted: {exc.strerror or exc}"))
    with contextlib.suppress(OSError):
        (folder / MANIFEST).unlink(missing_ok=True)
    for d in sorted((p for p in folder.rglob("*") if p.is_dir() and p.relative_to(folder).as_posix() in ours),
                    key=lambda p: -len(p.parts)):
        with contextlib.suppress(OSError):  # not empty: something of the user's is in it
            d.rmdir()
    try:
        folder.rmdir()
    except OSError as exc:
        if not left:  # a file appeared after the listing
            left.append((folder.name, f"cannot be deleted: {exc.strerror or exc}"))
    return left
