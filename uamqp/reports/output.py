"""Output paths: checked before any computation, and written so that nothing is half done.

A results folder is written into a temporary sibling (``.<name>.tmp-*``) and moved into place
when complete, so a folder always holds one whole run (or the earlier one, untouched), never
a mix. Only a uamqp results folder (it holds :data:`MARKER`) or an empty folder is replaced.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from uamqp.errors import OutputError

MARKER = ".uamqp-results"
"""File that marks a folder as a uamqp results folder (JSON: its kind)."""
# What earlier versions wrote without a marker: a folder holding only these is ours too.
_LEGACY_NAMES = {"trajectory.csv", "steps.csv", "summary.json", "scenario.yaml", "strobe.png",
                 "time_series.png", "comparison.json", "comparison.md", "comparison.png",
                 "bench.json", "bench_step_times.png", "reproduction.json"}


def _writable_parent(path: Path, shown: str) -> None:
    """The nearest existing ancestor of ``path`` must be a writable folder."""
    parent = path.parent
    while not parent.exists():
        if parent.is_symlink() or parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(shown, f"{str(parent)!r} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(shown, f"no permission to write in {str(parent)!r}")


def is_results_folder(path: Path) -> bool:
    """Whether ``path`` is a folder uamqp may replace: empty, marked, or holding only what
    uamqp writes (per-method sub-folders of a comparison or reproduction included)."""
    if (path / MARKER).is_file():
        return True
    for entry in path.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            if not (entry / MARKER).is_file() and not (
                    any(entry.iterdir()) and is_results_folder(entry)):
                return False
        elif entry.name not in _LEGACY_NAMES:
            return False
    return True


def check_output_folder(path: Path | str) -> Path:
    """Check, before computing, that ``path`` can become a results folder.

    Raises:
        OutputError: it is a file, lies under a file, cannot be written, or is a folder that
            is not a uamqp results folder.
    """
    path = Path(path)
    shown = str(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise OutputError(shown, "it is an existing file, not a folder")
        if not is_results_folder(path):
            raise OutputError(shown, "it is a folder that uamqp did not write (no "
                              f"{MARKER} file); choose another --out or empty it")
    _writable_parent(path, shown)
    return path


def check_output_file(path: Path | str) -> Path:
    """Check, before computing, that the file ``path`` can be written.

    Raises:
        OutputError: it is a folder, lies under a file, or cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(str(path), "it is an existing folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(str(path), "no permission to overwrite it")
    _writable_parent(path, str(path))
    return path


@contextmanager
def results_folder(path: Path | str, kind: str) -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write into; on success it replaces ``path``,
    on any error it is removed and ``path`` is left as it was.

    Raises:
        OutputError: ``path`` fails :func:`check_output_folder`, or a write fails.
    """
    path = Path(os.path.abspath(check_output_folder(path)))  # "." has no name to move
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; results are not
    except OSError as e:
        raise OutputError(str(path), e.strerror or str(e)) from e
    try:
        yield tmp
        (tmp / MARKER).write_text(json.dumps({"kind": kind}) + "\n", encoding="utf-8")
        _replace(tmp, path)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise OutputError(str(path), e.strerror or str(e)) from e
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _replace(tmp: Path, path: Path) -> None:
    """Move the complete folder ``tmp`` to ``path``, the earlier one (if any) out of the way
    first and deleted last."""
    if not path.exists():
        os.replace(tmp, path)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old-", dir=path.parent))
    os.replace(path, old / "x")
    os.replace(tmp, path)
    shutil.rmtree(old, ignore_errors=True)


def _umask() -> int:
    """The process's file-creation mask (read without changing it for longer than a call)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_file(path: Path | str, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary sibling (never a half-written file).

    Raises:
        OutputError: the file cannot be written.
    """
    path = check_output_file(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; a report is not
        os.replace(tmp, path)
    except OSError as e:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        raise OutputError(str(path), e.strerror or str(e)) from e
    return path
