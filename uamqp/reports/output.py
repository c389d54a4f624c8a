"""Output paths: checked before any computation, and written so that nothing is half done.

A results folder is written into a temporary sibling (``.<name>.tmp-<pid>-*``) and swapped
into place when complete (one ``renameat2(RENAME_EXCHANGE)`` on Linux; elsewhere two renames,
the earlier folder parked in ``.<name>.old-<pid>-*`` in between), so a folder always holds one
whole run (or the earlier one, untouched), never a mix. A write killed half-way is repaired at
the next start: a parked earlier folder whose place is empty is put back, and the temporary
and parked copies of dead processes are deleted.

Only a uamqp results folder of the same kind (its :data:`MARKER` names the kind: ``run``,
``compare``, ``bench``, ``spatial``, ``reproduce``, ``sweep``) or an empty folder is replaced;
never the working directory or one of its parents.
"""

from __future__ import annotations

import ctypes
import errno
import json
import logging
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from uamqp.errors import OutputError, ParameterError

logger = logging.getLogger(__name__)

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


def folder_kind(path: Path) -> str | None:
    """The kind a results folder's marker names (``None``: no marker, or a folder of an
    earlier version holding only what uamqp writes, kind read from its files; ``"?"``: a
    marker that is not ``{"kind": ...}``)."""
    marker = Path(path) / MARKER
    if not marker.is_file():
        names = {p.name for p in Path(path).iterdir()} if Path(path).is_dir() else set()
        for name, kind in (("comparison.json", "compare"), ("bench.json", "bench"),
                           ("reproduction.json", "reproduce"), ("summary.json", "run")):
            if name in names:
                return kind
        return None
    try:
        data = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return "?"
    kind = data.get("kind") if isinstance(data, dict) else None
    return kind if isinstance(kind, str) and kind else "?"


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


def check_output_folder(path: Path | str, kind: str | None = None, *, recover: bool = True
                        ) -> Path:
    """Check, before computing, that ``path`` can become a results folder of ``kind``
    (any kind if ``None``); first repair a write of it that was killed half-way
    (:func:`recover_folder`).

    Raises:
        OutputError: it is a file, lies under a file, cannot be written, is the working
            directory or one of its parents, is a folder that is not a uamqp results folder,
            or is a results folder of another kind.
    """
    path = Path(path)
    shown = str(path)
    _not_cwd(path, shown)
    if recover:
        recover_folder(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise OutputError(shown, "it is an existing file, not a folder")
        if not is_results_folder(path):
            raise OutputError(shown, "it is a folder that uamqp did not write (no "
                              f"{MARKER} file); choose another --out or empty it")
        found = folder_kind(path)
        if kind is not None and found is not None and found != kind:
            what = "a damaged marker" if found == "?" else f"the results of a {found!r} command"
            raise OutputError(shown, f"it holds {what} ({MARKER}), not of {kind!r}; choose "
                              "another --out (uamqp replaces only a folder of its own kind)")
    _writable_parent(path, shown)
    return path


def _not_cwd(path: Path, shown: str) -> None:
    """``path`` must not be the working directory or one of its parents (replacing it would
    leave the shell in a deleted folder)."""
    try:
        here, target = Path.cwd().resolve(), path.resolve()
    except (OSError, RuntimeError):
        return
    if target == here or target in here.parents:
        what = "the working directory" if target == here else "a parent of the working directory"
        raise OutputError(shown, f"it is {what}; uamqp replaces a results folder whole, so "
                          "name a sub-folder (e.g. --out results)")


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


SPATIAL_MARKERS = ("<!-- spatial-results:begin -->", "<!-- spatial-results:end -->")
SPATIAL_CMP_MARKERS = ("<!-- spatial-comparisons:begin -->", "<!-- spatial-comparisons:end -->")
"""The comment pairs that ``uamqp spatial`` writes its table and comparisons between."""


def check_marked_file(field: str, path: Path | str, markers: list[str]) -> Path:
    """``path`` if it is an existing text file holding every string of ``markers`` (the
    comment pairs a generated block goes between), checked before computing.

    Raises:
        ParameterError: naming ``field``, the path, and the markers it needs or lacks.
    """
    need = "an existing Markdown file with the markers " + ", ".join(markers)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ParameterError(field, str(path), f"{need} ({e.__class__.__name__})") from e
    missing = [m for m in markers if m not in text]
    if missing:
        raise ParameterError(field, str(path), f"{need} (missing: {', '.join(missing)})")
    return Path(path)


@contextmanager
def results_folder(path: Path | str, kind: str, *, recover: bool = True) -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write into; on success it replaces ``path``,
    on any error it is removed and ``path`` is left as it was.

    Raises:
        OutputError: ``path`` fails :func:`check_output_folder`, or a write fails.
    """
    # the absolute path: "." has no name to move
    path = Path(os.path.abspath(check_output_folder(path, kind, recover=recover)))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-{os.getpid()}-",
                                    dir=path.parent))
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
    """Move the complete folder ``tmp`` to ``path``: one atomic exchange with the earlier
    folder where the system has it (which then lies in ``tmp`` and is deleted), else the
    earlier one parked in ``.<name>.old-<pid>-*`` first and deleted last (a kill in between
    is repaired by :func:`recover_folder` at the next start)."""
    if not path.exists():
        os.replace(tmp, path)
        return
    if _exchange(tmp, path):
        shutil.rmtree(tmp, ignore_errors=True)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old-{os.getpid()}-", dir=path.parent))
    os.replace(path, old / "x")
    os.replace(tmp, path)
    shutil.rmtree(old, ignore_errors=True)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders ``a`` and ``b`` atomically (Linux ``renameat2(RENAME_EXCHANGE)``);
    False where the C library or the file system has no such call.

    Raises:
        OSError: the call exists and failed for another reason.
    """
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                   ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True


_LEFTOVER = re.compile(r"^\.(?P<name>.+)\.(?P<role>tmp|old)-(?:(?P<pid>\d+)-)?[^-]*$")


def _leftovers(parent: Path, name: str | None = None) -> list[tuple[Path, str, str]]:
    """``(entry, role, name)`` of the temporary (``tmp``) and parked (``old``) copies in
    ``parent`` (of the folder ``name`` only, if given) left by processes no longer running
    (or by versions that did not record the process)."""
    found = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return []
    for entry in entries:
        m = _LEFTOVER.match(entry.name)
        if m is None or (name is not None and m["name"] != name) or not entry.is_dir():
            continue
        if m["pid"] is None or not _pid_alive(int(m["pid"])):
            found.append((Path(entry.path), m["role"], m["name"]))
    return found


def recover_folder(path: Path | str, *, children: bool = False) -> list[str]:
    """Repair a write of the results folder ``path`` killed half-way (with ``children``:
    of every folder in ``path``, e.g. a sweep's ``cases/``): a missing folder whose earlier
    copy is parked beside it is put back; the temporary and parked copies of processes no
    longer running are deleted. Returns what was done (one line each, also logged as a
    warning)."""
    path = Path(os.path.abspath(path))
    parent, name = (path, None) if children else (path.parent, path.name)
    done: list[str] = []
    for entry, role, owner in sorted(_leftovers(parent, name), key=lambda e: e[1] == "tmp"):
        target = parent / owner
        try:
            if role == "old" and (entry / "x").is_dir() and not target.exists():
                os.replace(entry / "x", target)
                done.append(f"restored {target} from an interrupted write ({entry.name})")
            shutil.rmtree(entry)
            if role == "tmp":
                done.append(f"removed {entry}, left by an interrupted write")
        except OSError:
            continue
    for line in done:
        logger.warning(line)
    return done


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


FINISHED = ("completed", "degraded")
"""Statuses of a run that went to the end of its task."""


def run_destination(path: Path | str, status: str) -> Path:
    """Where the results folder of a run ending with ``status`` goes: ``path``, unless the
    run stopped early and ``path`` holds an earlier run that went to the end, which is kept;
    the stopped run's record then goes beside it, in ``<path>.<status>``."""
    path = Path(path)
    if status in FINISHED or not (path / "summary.json").is_file():
        return path
    if folder_kind(path) != "run":
        return path
    try:
        earlier = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return path
    if not isinstance(earlier, dict) or earlier.get("status") not in FINISHED:
        return path
    return path.with_name(f"{path.name}.{status}")


def destination_note(requested: Path | str, written: Path | str) -> str | None:
    """The line telling where a stopped run went when it did not replace ``requested``."""
    if Path(os.path.abspath(requested)) == Path(os.path.abspath(written)):
        return None
    return (f"this run stopped early, so the earlier completed run in {requested} is kept; "
            f"this run's record is in {written}")
