"""Where a build is written, without ever losing a file scenekit did not write.

A build is written whole into a hidden staging folder beside ``out`` and then
published:

- ``out`` does not exist (or is an empty folder): the staging folder is
  renamed to ``out``, in one step.
- ``out`` is a previous scenekit build (its ``report.json`` says
  ``"generator": "scenekit"`` and lists the build's files): only the files that
  build wrote, and those this one writes, are replaced; anything else in the
  folder stays as it is.
- ``out`` holds anything else: refused with :class:`OutputError` (the CLI's
  exit 3), unless ``force``: then it is treated as a previous build with no
  files of its own.

``out`` at or above the scene's own folder, or a file at the ``out`` path, is
always refused. Files are swapped in with renames inside one filesystem; the
old ones are kept aside until every new one is in place and put back if
anything fails, and ``report.json`` is moved out first and in last, so a
folder with a ``report.json`` is always one whole build.

Staging and backup folders are named ``.<out>.partial-<host>-<pid>-*`` and
``.<out>.old-<host>-<pid>-*``; those left by a process that no longer runs
(killed by SIGKILL, a power cut) are removed by the next build beside them.

What is published is readable by all: files 0644 and folders 0755, the build
folder itself included (the staging folder is made 0700, as every temporary
folder is, and files written through a temporary file are 0600).

SIGINT and SIGTERM: :func:`interrupt_signals` (the CLI's) turns both into
:class:`Interrupted`; a signal that some library swallowed is still seen,
since :func:`staged_output` checks :func:`interrupted` before publishing.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from assetio.errors import SceneError

__all__ = [
    "GENERATOR",
    "MANIFEST",
    "Interrupted",
    "OutputError",
    "check_output",
    "interrupt_signals",
    "interrupted",
    "staged_output",
]

GENERATOR = "scenekit"
"""``report.json``'s ``generator``: the mark of a folder scenekit built."""

MANIFEST = "report.json"
"""The file that lists a build's own files (``files``); published last."""

_HOST = re.sub(r"[^A-Za-z0-9]", "_", socket.gethostname())[:40] or "host"
_SIDE = re.compile(r"^\.(?P<name>.+)\.(?:partial|old)-(?P<host>[A-Za-z0-9_]+)-(?P<pid>\d+)-")


class OutputError(SceneError):
    """The output path cannot be written without losing files that are not scenekit's."""


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum


_received: int | None = None


def interrupted() -> int | None:
    """The signal :func:`interrupt_signals` caught, if one came (else None)."""
    return _received


@contextmanager
def interrupt_signals() -> Iterator[None]:
    """Within the block SIGINT and SIGTERM raise :class:`Interrupted` in the main thread."""
    global _received

    def handler(signum, _frame):
        global _received
        _received = signum
        raise Interrupted(signum)

    _received = None
    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _received = None


def _own_files(out: Path) -> list[str] | None:
    """The files of the scenekit build at ``out`` (relative), or None if it is not one."""
    try:
        report = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(report, dict) or report.get("generator") != GENERATOR:
        return None
    files = report.get("files")
    if not isinstance(files, list):
        return None
    return [f for f in files if isinstance(f, str) and _inside(out, f)] + [MANIFEST]


def _inside(out: Path, rel: str) -> bool:
    """``rel`` names a file inside ``out`` (no ``..``, not absolute, no link on the way)."""
    path = Path(rel)
    if path.is_absolute() or ".." in path.parts or not path.parts:
        return False
    here = out
    for part in path.parts[:-1]:
        here = here / part
        if here.is_symlink():
            return False
    return True


def check_output(out: Path, *, scene_dir: Path | None = None, force: bool = False) -> None:
    """Raise :class:`OutputError` if writing ``out`` could lose a file scenekit did not write."""
    resolved = out.resolve()
    if scene_dir is not None:
        scene_dir = scene_dir.resolve()
        if scene_dir == resolved or resolved in scene_dir.parents:
            raise OutputError(
                f"-o {out}: is the scene's own folder or above it ({scene_dir}); "
                "choose a folder beside or inside it"
            )
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise OutputError(f"-o {out}: exists and is not a folder; choose another path")
    if not out.is_dir() or force or _own_files(out) is not None:
        return
    if any(out.iterdir()):
        raise OutputError(
            f"-o {out}: the folder exists and is not a scenekit build (no report.json written "
            "by scenekit); choose an empty or new folder, or pass --force to write into it "
            "(only the files scenekit writes are replaced)"
        )


def _remove_stale(out: Path) -> None:
    """Remove staging and backup folders beside ``out`` whose process has died."""
    try:
        siblings = list(out.parent.iterdir())
    except OSError:
        return
    for path in siblings:
        m = _SIDE.match(path.name)
        if not m or m["name"] != out.name or m["host"] != _HOST or not path.is_dir():
            continue
        if not _alive(int(m["pid"])):
            shutil.rmtree(path, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _side_folder(out: Path, kind: str) -> Path:
    prefix = f".{out.name}.{kind}-{_HOST}-{os.getpid()}-"
    return Path(tempfile.mkdtemp(prefix=prefix, dir=out.parent))


@contextmanager
def staged_output(
    out: str | os.PathLike, *, scene_dir: Path | None = None, force: bool = False
) -> Iterator[Path]:
    """An empty folder to write a build into; published to ``out`` when the block ends.

    Raises :class:`OutputError` (before anything is written) when ``out`` may
    not be written; when the block raises, or a signal came, nothing is published.
    """
    out = Path(out)
    check_output(out, scene_dir=scene_dir, force=force)
    out.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(out)
    staging = _side_folder(out, "partial")
    try:
        yield staging
        if interrupted() is not None:  # a signal some library swallowed
            raise Interrupted(interrupted())
        check_output(out, scene_dir=scene_dir, force=force)  # it may have changed meanwhile
        _open_modes(staging)
        _publish(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


FILE_MODE = 0o644
FOLDER_MODE = 0o755


def _open_modes(folder: Path) -> None:
    """Every file under ``folder`` 0644, every folder (``folder`` too) 0755; links left alone."""
    os.chmod(folder, FOLDER_MODE)
    for path in folder.rglob("*"):
        if path.is_symlink():
            continue
        os.chmod(path, FOLDER_MODE if path.is_dir() else FILE_MODE)


def _files(folder: Path) -> list[str]:
    return sorted(
        str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink()
    )


def _publish(staging: Path, out: Path) -> None:
    if not out.exists() or (out.is_dir() and not any(out.iterdir())):
        if out.exists():
            out.rmdir()
        staging.rename(out)
        return
    new = _files(staging)
    old = [f for f in _own_files(out) or () if f not in new]
    _swap(staging, out, new, old)


def _manifest_first(files: Iterable[str]) -> list[str]:
    return sorted(set(files), key=lambda f: (f != MANIFEST, f))


def _swap(staging: Path, out: Path, new: list[str], old: list[str]) -> None:
    """Move ``old`` and whatever ``new`` replaces aside, ``new`` in; undo it all on failure.

    ``report.json`` leaves first and arrives last: a folder with one is one whole build.
    """
    backup = _side_folder(out, "old")
    aside: list[str] = []
    moved: list[str] = []
    try:
        for rel in _manifest_first([*old, *new]):
            if _inside(out, rel) and ((out / rel).is_file() or (out / rel).is_symlink()):
                _move(out / rel, backup / rel)
                aside.append(rel)
        for rel in reversed(_manifest_first(new)):
            if not _inside(out, rel):
                raise OutputError(f"-o {out}: {rel} would be written through a link")
            _move(staging / rel, out / rel)
            moved.append(rel)
    except BaseException:
        for rel in reversed(moved):
            _move(out / rel, staging / rel)
        for rel in reversed(aside):
            _move(backup / rel, out / rel)
        raise
    else:
        _prune(out, old)
    finally:
        shutil.rmtree(backup, ignore_errors=True)


def _move(src: Path, dst: Path) -> None:
    for folder in reversed([dst.parent, *dst.parent.parents]):
        if not folder.exists():
            folder.mkdir(exist_ok=True)
            os.chmod(folder, FOLDER_MODE)  # not the umask's: see the module doc
    os.rename(src, dst)


def _prune(out: Path, removed: list[str]) -> None:
    """Remove the folders that only held files of the previous build."""
    folders = {p for rel in removed for p in Path(rel).parents if p != Path(".")}
    for folder in sorted(folders, key=lambda p: len(p.parts), reverse=True):
        try:
            (out / folder).rmdir()
        except OSError:  # not empty: something else lives there
            pass
