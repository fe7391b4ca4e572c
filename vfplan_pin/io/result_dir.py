"""Result folders, written whole or not at all, and never over a user's files.

The whole result folder is first written next to its destination under a
temporary name, then renamed into place, so an interrupted run leaves either
the complete previous folder, the complete new one, or none.

Nothing of the user's is lost: a folder is replaced only when it is absent,
empty, or was written by vfplan (it holds the marker :data:`MARKER`, a JSON
file naming the tool, its version, the command and the files written, and
nothing else than those files).  Anything else is refused, before any work,
with one line naming the flag.  (Standard library only: every command checks
its ``--out`` with this before it loads anything heavy.)
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path

from vfplan_pin.errors import OutputError

__all__ = ["write_result_dir", "check_result_dir", "atomic_write_text", "check_out_path", "check_out_file",
           "write_temp_beside", "out_path_arg", "is_replaceable_result_dir", "result_files", "set_command", "MARKER",
           "HEAD_BYTES"]


def _umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _file_mode() -> int:
    """The mode of a new file as ``open()`` would make it: ``0o666 & ~umask``."""
    return 0o666 & ~_umask()


def atomic_write_text(path: Path, text: str | bytes) -> None:
    """Write a file through a temporary file in the same folder and rename it into place.

    The file gets the mode ``open()`` would give it (``0o666 & ~umask``; the temporary file is made 0600);
    a failure leaves neither the temporary file nor a partial ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = write_temp_beside(path, text)
    try:
        os.replace(tmp, path)
    except OSError as exc:
        os.unlink(tmp)
        raise OSError(exc.errno, exc.strerror, str(path)) from None  # name the file asked for, not the temporary
    except BaseException:
        os.unlink(tmp)
        raise


def write_temp_beside(path: Path, text: str | bytes) -> Path:
    """``text`` written to a new temporary file in ``path``'s folder, mode ``0o666 & ~umask``; its path.

    The caller renames it into place (``os.replace``) or removes it.  A failure here leaves nothing.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("utf-8") if isinstance(text, str) else text)
        os.chmod(tmp, _file_mode())
    except OSError as exc:
        os.unlink(tmp)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        os.unlink(tmp)
        raise
    return Path(tmp)


#: The marker file of a result folder written by vfplan (JSON: tool, version, command, files).
MARKER = ".vfplan-result"
#: The ``tool`` the marker names.
TOOL = "vfplan"
#: The command line recorded in the next marker (the CLI sets it; the API leaves ``vfplan (python API)``).
_command: list[str] = []


def set_command(argv: list[str] | None) -> None:
    """Record the command line (without the program name) that the markers written from now on name."""
    _command[:] = [str(a) for a in (argv or [])]


def _version() -> str:
    try:
        return metadata.version("vfplan-pin")
    except metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree not installed
        return "unknown"


def _marker_text(files: list[str]) -> str:
    cmd = "vfplan " + " ".join(_command) if _command else "vfplan (python API)"
    return json.dumps({"tool": TOOL, "version": _version(), "command": cmd, "files": sorted(files)},
                      indent=1) + "\n"


def write_result_dir(out_dir: Path, files: Mapping[str, str | bytes], flag: str = "--out") -> None:
    """Write a whole result folder atomically (temp folder, then rename), with its marker :data:`MARKER`.

    ``out_dir`` is replaced only when :func:`check_result_dir` allows it (absent, empty, or a folder
    vfplan wrote and nothing else since); the files get the modes ``open()`` would give them.
    """
    out_dir = Path(out_dir)
    check_result_dir(out_dir, flag)
    for name in files:
        if name == MARKER or not name or "/" in name or name in (".", ".."):
            raise ValueError(f"write_result_dir: a plain file name, not {name!r}")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    mode = _file_mode()
    tmp: Path | None = None
    old = None
    try:  # from the moment the temporary folder exists: an interrupt anywhere below removes it
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=out_dir.parent))
        os.chmod(tmp, 0o777 & ~_umask())
        for name, content in {**files, MARKER: _marker_text(list(files))}.items():
            data = content.encode("utf-8") if isinstance(content, str) else content
            with open(tmp / name, "wb") as fb:
                fb.write(data)
            os.chmod(tmp / name, mode)
        if out_dir.exists():
            check_result_dir(out_dir, flag)  # again, just before replacing it
            old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
            os.replace(out_dir, old)
        os.replace(tmp, out_dir)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and old.exists() and not out_dir.exists():
            os.replace(old, out_dir)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def out_path_arg(text: str) -> Path:
    """Argparse ``type=`` of an output flag: a path, refusing an empty one (``Path("")`` would be ``.``)."""
    import argparse

    if not str(text).strip():
        raise argparse.ArgumentTypeError(f"a path, not empty (got {text!r})")
    return Path(text)


def check_out_path(path: Path | str, flag: str = "--out") -> Path:
    """Refuse an output path that can never be written.

    Empty, ``.``, the working folder or one of its parents, a filesystem root, or a path under a regular file.

    Raises:
        vfplan_pin.errors.OutputError: naming ``flag``.
    """
    raw = str(path)
    if raw.strip() == "":
        raise OutputError("<command line>", flag, "a path (not empty)", raw)
    p = Path(raw)
    try:
        full = p.resolve()
        cwd = Path.cwd().resolve()
    except (OSError, RuntimeError) as exc:
        raise OutputError("<command line>", flag, f"a path that can be resolved ({exc})", raw) from None
    if p.name in ("", ".", "..") or full == cwd or full in cwd.parents or full.parent == full:
        raise OutputError("<command line>", flag, "a path of its own, not the working folder, one of its "
                          "parents or a filesystem root", raw)
    for parent in full.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError("<command line>", flag, f"a path in a folder; {parent} is a file", raw)
            break
    return p


def check_out_file(path: Path | str, flag: str, ours: Callable[[bytes], bool], what: str) -> Path:
    """Refuse, before any work, an output file that would replace something not vfplan's.

    ``path`` may be new, or an existing regular file whose first :data:`HEAD_BYTES` bytes ``ours``
    recognises as vfplan's own (a header comment, a PNG's ``Software`` text).

    Raises:
        vfplan_pin.errors.OutputError: naming ``flag``: not a path of its own (:func:`check_out_path`), a folder, or a
            file vfplan did not write.
    """
    p = check_out_path(path, flag)
    if p.is_symlink() or (p.exists() and not p.is_file()):
        raise OutputError("<command line>", flag, f"{what}, not a folder or a link", str(p))
    if p.exists():
        try:
            with open(p, "rb") as fh:
                head = fh.read(HEAD_BYTES)
        except OSError as exc:
            raise OutputError("<command line>", flag, f"{what} that can be read ({exc.strerror})", str(p)) from None
        if not ours(head):
            raise OutputError("<command line>", flag, f"{what}: a new file or one vfplan wrote; refusing to "
                              "replace a file vfplan did not write", str(p))
    return p


#: How much of an existing output file :func:`check_out_file` reads to recognise it [bytes].
HEAD_BYTES = 4096


def check_result_dir(out_dir: Path, flag: str = "--out") -> None:
    """Refuse, before anything is planned or written, a result folder :func:`write_result_dir` would refuse.

    A folder may be replaced only when it is absent, empty, or was written by vfplan: it holds the
    marker :data:`MARKER` and nothing but the files the marker lists (a file of yours in it, or a
    sub-folder, and it is refused: nothing is deleted).

    Raises:
        vfplan_pin.errors.OutputError: ``out_dir`` is not a path of its own (see :func:`check_out_path`), is a file, or
            is a folder that holds anything vfplan did not write there.
    """
    out_dir = check_out_path(out_dir, flag)
    if out_dir.is_symlink() or (out_dir.exists() and not out_dir.is_dir()):
        raise OutputError("<command line>", flag, "a folder (absent, empty or one vfplan wrote), not a file",
                          str(out_dir))
    if out_dir.exists() and not is_replaceable_result_dir(out_dir):
        raise OutputError("<command line>", flag, "a new folder, an empty one, or one vfplan wrote (with its "
                          f"{MARKER} marker and nothing else than the files it lists); refusing to replace it",
                          str(out_dir))


def result_files(path: Path) -> list[str] | None:
    """The files a vfplan result folder's marker lists, or ``None`` when ``path`` holds no valid marker."""
    m = Path(path) / MARKER
    try:
        if not m.is_file() or m.is_symlink() or m.stat().st_size > 1_000_000:
            return None
        data = json.loads(m.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and data.get("tool") == TOOL and isinstance(data.get("files"), list)
            and all(isinstance(f, str) for f in data["files"])):
        return None
    return list(data["files"])


def is_replaceable_result_dir(path: Path) -> bool:
    """An existing folder we may replace: empty, or one vfplan wrote (:data:`MARKER`, nothing else)."""
    p = Path(path)
    if not p.is_dir() or p.is_symlink():
        return False
    try:
        entries = list(p.iterdir())
    except OSError:
        return False
    if not entries:
        return True
    listed = result_files(p)
    if listed is None:
        return False
    allowed = set(listed) | {MARKER}
    return all(e.name in allowed and e.is_file() and not e.is_symlink() for e in entries)


