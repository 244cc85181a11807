"""Atomic file output: a reader never sees a half-written file, and an interrupted write loses nothing.

Outputs are checked before any work (:func:`check_output_file`, :func:`prepare_dir`, :func:`check_output_folder`)
and written through a temporary file and a rename (:func:`atomic_write_bytes`) that never replaces a symbolic link,
a FIFO or a device. A folder that is one output (a trained model, a dataset) is written beside its target and
renamed into place as a whole (:func:`replaced_folder`), so that it never mixes files of two runs. Every failure of
the file system (permission denied, a read-only folder, a full disk) is an :class:`OutputError`: one line naming the
path and the reason.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO

from relopush_env.errors import RelopushError


class OutputError(RelopushError, OSError):
    """An output cannot be written: ``"<path>: <reason>"`` (also an ``OSError``, which is what it reports)."""


def describe_os_error(exc: OSError) -> str:
    """The reason of an ``OSError`` in words (``Permission denied``, ``No space left on device``)."""
    return exc.strerror or str(exc) or type(exc).__name__


def check_output_file(path: str | Path) -> Path:
    """Check, before any work, that ``path`` can be written as a regular file; returns it.

    An existing target must be a regular file: a rename over a device, a FIFO, a socket or a symlink would replace
    it (as root, ``/dev/null`` itself). Missing parent folders are fine (they are created); an existing parent must
    be a writable folder.

    Raises:
        RelopushError: One line naming the path and what is wrong with it.
    """
    p = Path(path)
    if p.is_symlink():
        raise RelopushError(f"{p}: is a symbolic link; refusing to replace it (write to the file it points to)")
    if p.is_dir():
        raise RelopushError(f"{p}: is a directory, not a file")
    if p.exists() and not p.is_file():
        raise RelopushError(f"{p}: is not a regular file (a device, FIFO or socket); refusing to replace it")
    _check_parent(p, p.parent)
    return p


def _check_parent(p: Path, parent: Path, why: str = "") -> None:
    """Refuse an output ``p`` whose nearest existing ancestor ``parent`` (or above) is not a writable folder."""
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise RelopushError(f"{p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise RelopushError(f"{p}: the folder {parent} is not writable{why}")


def prepare_dir(path: str | Path) -> Path:
    """Create an output folder (and its parents) and check that it is a writable folder; returns it.

    Raises:
        RelopushError: One line naming the path: it is a file, or it cannot be created or written.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise RelopushError(f"{p}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{p}: cannot create the folder: {describe_os_error(exc)}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise RelopushError(f"{p}: the folder is not writable")
    return p


def check_output_folder(path: str | Path, files: Sequence[str] | None = None) -> Path:
    """Check, before any work, that ``path`` can be replaced as a whole by a folder (:func:`replaced_folder`).

    The target must be missing or a real folder (a symbolic link would be replaced by a folder, not written
    through), and its parent writable (the new folder is written beside it). With ``files``, the names the folder
    holds, an existing folder may hold only those (each a regular file) and leftovers of interrupted atomic writes:
    anything else would be deleted with the old folder.

    Returns:
        The path.

    Raises:
        RelopushError: One line naming the path and what is wrong with it.
    """
    p = Path(path)
    if p.is_symlink():
        raise RelopushError(f"{p}: is a symbolic link; refusing to replace it (give the folder it points to)")
    if p.exists() and not p.is_dir():
        raise RelopushError(f"{p}: exists and is not a folder")
    if files is not None and p.is_dir():
        for entry in sorted(p.iterdir()):
            if entry.name in files:
                check_output_file(entry)
            elif not (entry.name.startswith(".") and entry.name.endswith(".tmp")):
                raise RelopushError(
                    f"{entry}: not one of the files this command writes ({', '.join(files)}); refusing to delete it "
                    "with the folder it replaces: use a new or empty folder"
                )
    _check_parent(p, _absolute(p).parent, " (the new folder is written beside the old)")
    return p


def _absolute(path: Path) -> Path:
    """``path`` made absolute without following links (``.`` and ``a/..`` get a real name and parent)."""
    return Path(os.path.abspath(path))


@contextlib.contextmanager
def replaced_folder(path: str | Path, files: Sequence[str] | None = None) -> Iterator[Path]:
    """A new empty folder beside ``path`` to write its contents into; it replaces ``path`` when the block ends.

    The old folder (if any) is renamed away and the new one renamed into place, then the old one is deleted; a
    block that raises leaves the old folder as it was and deletes the new one. A crash between the two renames
    leaves the old folder beside the target as ``.NAME.old-*``.

    Args:
        path: The folder to replace (:func:`check_output_folder`, checked again here).
        files: The names the folder holds (:func:`check_output_folder`); ``None``: any.

    Raises:
        RelopushError: The target cannot be replaced (:func:`check_output_folder`).
        OutputError: The file system refused.
    """
    final = _absolute(check_output_folder(path, files))
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        build = Path(tempfile.mkdtemp(prefix=f".{final.name}.new-", dir=final.parent))
        os.chmod(build, 0o777 & ~_umask())  # mkdtemp makes it private; a folder gets the mode a mkdir would give it
    except OSError as exc:
        raise OutputError(f"{path}: cannot create the folder: {describe_os_error(exc)}") from None
    try:
        yield build
        _swap(build, final, path)
    finally:
        shutil.rmtree(build, ignore_errors=True)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _swap(build: Path, final: Path, shown: str | Path) -> None:
    """Put the folder ``build`` in the place of ``final`` (old folder renamed away, then deleted)."""
    try:
        if not final.exists():
            os.replace(build, final)
            return
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
        os.replace(final, old)  # over the empty folder just made, so that the name is ours
        try:
            os.replace(build, final)
        except OSError:
            os.replace(old, final)
            raise
        shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        raise OutputError(f"{shown}: cannot replace the folder: {describe_os_error(exc)}") from None


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and an atomic rename.

    Missing parent folders are created. Returns the path written.

    Raises:
        RelopushError: The target is not a regular file (see :func:`check_output_file`).
        OutputError: The file system refused (permission, read-only folder, full disk); nothing was replaced.
    """
    p = check_output_file(path)
    try:
        _write_replace(p, data)
    except OSError as exc:
        raise OutputError(f"{p}: cannot write: {describe_os_error(exc)}") from None
    return p


def _write_replace(p: Path, data: bytes) -> None:
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        # mkstemp creates the file private (0600); give it the mode a plain open() would (0666 minus the umask).
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def exclusive(path: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (through ``path.lock`` beside it) for the ``with`` block.

    Resumable jobs rewrite their whole table after every row from what they hold in memory; two jobs writing the
    same table would drop each other's rows, so the second one is refused at once. The lock file is removed when
    the block ends (a finished run leaves nothing behind); a run that opened it just before it was removed sees
    that the file it locked is no longer the one at the path and takes the new one.

    Raises:
        RelopushError: Another process holds the lock.
        OutputError: The lock file cannot be created.
    """
    import fcntl

    target = Path(path)
    lock = target.with_name(target.name + ".lock")
    while True:
        try:
            fh = open(lock, "a", encoding="utf-8")  # noqa: SIM115 -- closed below
        except OSError as exc:
            raise OutputError(f"{lock}: cannot create the lock file: {describe_os_error(exc)}") from None
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise RelopushError(
                f"{target} is being written by another run (lock {lock}); wait for it to end or use another folder"
            ) from None
        if _same_file(fh, lock):
            break
        fh.close()  # removed by the run that held it between our open and our lock: lock the new one
    with fh:
        try:
            yield
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(lock)  # while still locked, so that no other run holds this lock file
            fcntl.flock(fh, fcntl.LOCK_UN)


def _same_file(fh: IO[str], path: Path) -> bool:
    """Whether the open file ``fh`` is the file now at ``path``."""
    try:
        at_path = os.stat(path)
    except FileNotFoundError:
        return False
    mine = os.fstat(fh.fileno())
    return (mine.st_dev, mine.st_ino) == (at_path.st_dev, at_path.st_ino)
