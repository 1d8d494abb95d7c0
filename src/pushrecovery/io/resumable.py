"""A table of runs that an interrupted command resumes: ``sweep`` and ``batch``.

The folder holds a JSON description of what runs (``sweep.json``, ``batch.json``) and a
CSV with one row per finished run, appended as each finishes. Started again with the same
description, the command skips the rows already there; another description in the
folder is an error that names what differs.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterable
from pathlib import Path

from pushrecovery.errors import PushRecoveryError, differences


def open_table(
    out: Path,
    meta_path: Path,
    csv_path: Path,
    meta: dict,
    kind: str,
    comparable: Callable[[dict, dict], tuple[dict, dict]] | None = None,
) -> Path | None:
    """Create ``out`` and write the description ``meta``, or check it against the one a
    run before wrote there; return the topmost folder created (see
    :func:`pushrecovery.io.run_folder.make_folder`).

    ``comparable(old, now)`` gives the two descriptions as they are compared (fields a
    later version added filled in, fields that may differ dropped); default: as they are.
    ``kind`` ("sweep", "batch") names the table in the messages.
    """
    from pushrecovery.io.run_folder import make_folder, remove_created, write_file_atomic

    created = make_folder(out)
    for p in (meta_path, csv_path):
        if p.exists() and not p.is_file():
            raise PushRecoveryError(f"{p} is not a file: use another --out folder")
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text())
            if not isinstance(old, dict):
                raise ValueError(f"a JSON {type(old).__name__}, not an object")
        except (OSError, ValueError) as exc:
            raise PushRecoveryError(
                f"{meta_path} is not a {kind} description ({exc}); use another --out folder to start a new one"
            ) from None
        now = json.loads(json.dumps(meta))
        old, now = comparable(old, now) if comparable is not None else (old, now)
        if old != now:
            # name what differs (angle, body.mass, forces...): the folder may be of a run long ago
            what = differences(old, now)
            raise PushRecoveryError(
                f"{out} holds a different {kind} ({meta_path}){': ' + what if what else ''}; remove the folder or "
                "give another --out"
            )
    else:
        if has_rows(csv_path):
            # rows whose description is gone: nothing says which run they are
            raise PushRecoveryError(
                f"{csv_path} has rows but {meta_path.name} beside it is missing, so they cannot be told to be "
                f"this {kind}'s: use another --out folder, or remove the file to start over"
            )
        try:
            write_file_atomic(meta_path, (json.dumps(meta, indent=2) + "\n").encode(), f"{kind} description")
        except PushRecoveryError:
            remove_created(out, created)  # nothing written: leave no empty folder behind
            raise
    drop_torn_row(csv_path)
    return created


def append_rows(
    out: Path,
    created: Path | None,
    csv_path: Path,
    columns: tuple[str, ...],
    rows: Iterable[dict],
    total: int,
    todo: int,
    desc: str,
    progress: bool,
) -> int:
    """Append ``rows`` (``todo`` of them, of ``total``) to ``csv_path`` as they come, with
    a progress bar; return how many were written. A run that fails before its first row
    removes the folder it created; an unwritable file is a one-line error that keeps the
    rows written so far."""
    from pushrecovery.io.run_folder import remove_created

    new_file = not csv_path.exists() or csv_path.stat().st_size == 0
    bar = None
    written = 0
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=total - todo, desc=desc, unit="push")
    try:
        with csv_path.open("a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=columns)
            if new_file:
                w.writeheader()
            for row in rows:
                w.writerow(row)
                fh.flush()
                written += 1
                if bar is not None:
                    bar.update(1)
    except PushRecoveryError:
        if written == 0:
            remove_created(out, created, tree=True)  # a run that never finished a row leaves nothing
        raise
    except OSError as exc:
        raise PushRecoveryError(
            f"cannot write {csv_path}: {exc.strerror or exc}; the rows written so far are kept, and the same "
            "command resumes from them"
        ) from None
    finally:
        if bar is not None:
            bar.close()
    return written


def drop_torn_row(csv_path: Path) -> None:
    """Cut a last row that an interrupted write left without its line end (a full disk,
    a killed process), so that a resumed run does that row again."""
    if not csv_path.exists():
        return
    with csv_path.open("rb+") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)


def has_rows(csv_path: Path) -> bool:
    """True if ``csv_path`` exists and has a line after its first (the header)."""
    if not csv_path.is_file():
        return False
    with csv_path.open("rb") as fh:
        fh.readline()
        return any(line.strip() for line in fh)
