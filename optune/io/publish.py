"""Output folders: checked, locked and published the same way by every command.

``optune tune``, ``compare --out``, ``reproduce`` and ``study`` write their results to
a folder DIR through one :class:`OutputDir`:

1. **Claim, before any computation** (:meth:`OutputDir.acquire`, or ``with``). DIR is
   resolved (absolute, symlinks followed). It is refused if it exists and is not a
   folder, if a missing parent folder cannot be created (e.g. a path under a regular
   file) or if DIR or the folder it goes in is not writable (``--out: ... not
   writable``: tried by creating a file, as the permission bits do not tell for root,
   a read-only mount or a virtual file system such as ``/proc``). Missing parent
   folders are created; they are removed again if the run publishes nothing.
2. **Lock.** An exclusive, non-blocking :func:`fcntl.flock` is taken on the lock file
   ``.DIR.lock`` beside DIR (in DIR's parent folder, so that it works before DIR
   exists and never appears among the results). A second writer of the same DIR is
   refused at once with ``--out: DIR is in use by another optune run (pid N) ...``
   (a :class:`~optune.errors.ConfigError`: exit 2) and writes nothing. The lock file
   holds the holder's pid (for that message only) and is deleted when the lock is
   released. A crashed or killed run cannot block DIR: the kernel releases a
   ``flock`` when its last file descriptor closes, i.e. when the process (and any
   child it forked) is gone; a lock file left behind by a killed run is reused by the
   next run, which removes it at the end.
3. **Publish, under the lock** (:meth:`OutputDir.publish`). Files are written into a
   fresh ``.DIR.tmp-XXXX`` folder beside DIR and fsynced; then the folder is renamed
   to DIR when DIR does not exist (one atomic step), or each file is moved into DIR
   with :func:`os.replace`, and the ``owned`` files of an earlier run that this run
   did not produce are deleted. Other files in DIR are kept. As every writer holds
   the lock from before its computation until its files are in place, the files of
   two runs never mix. ``study`` instead writes its resumable files straight into DIR
   (:meth:`OutputDir.make`, :func:`atomic_write`), under the same lock.

On a system without :mod:`fcntl` (Windows) there is no lock; everything else holds.
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType

from ..errors import ConfigError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]  # no module: the lock is skipped (below)

__all__ = ["OutputDir", "lock_path", "atomic_write", "fsync_dir"]


def _resolve(out: str | os.PathLike[str]) -> Path:
    return Path(out).expanduser().resolve()


def lock_path(out: str | os.PathLike[str]) -> Path:
    """The lock file of the output folder ``out``: ``.<name>.lock`` beside it.

    Parameters
    ----------
    out : path-like
        The output folder (need not exist).

    Returns
    -------
    Path
        ``<resolved parent>/.<name>.lock``.
    """
    p = _resolve(out)
    return p.parent / f".{p.name}.lock"


def fsync_dir(path: Path) -> None:
    """Flush a folder's entries to disk (best effort: errors are ignored)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, :func:`os.replace`)."""
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


class OutputDir:
    """An output folder claimed by this process: checked, locked, then published.

    Use it as a context manager: ``with OutputDir(out) as dest: ...`` claims ``out``
    on entry (see :meth:`acquire`) and releases it on exit (:meth:`release`).

    Parameters
    ----------
    out : path-like
        The output folder (created when the results are published).
    field : str
        The option named in error messages (default ``--out``).

    Attributes
    ----------
    given : Path
        ``out`` as given (used in messages and in the paths returned).
    path : Path
        ``out`` resolved (absolute, symlinks followed).
    lock_file : Path
        ``.<name>.lock`` beside :attr:`path`.
    """

    def __init__(self, out: str | os.PathLike[str], *, field: str = "--out") -> None:
        self.given = Path(out)
        self.field = field
        self.path = _resolve(out)
        self.lock_file = self.path.parent / f".{self.path.name}.lock"
        self._fd = -1
        self._made: list[Path] = []

    # ------------------------------------------------------------------ claim
    def __enter__(self) -> OutputDir:
        return self.acquire()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.release()

    @property
    def locked(self) -> bool:
        """Whether this object holds the folder's lock."""
        return self._fd >= 0

    def _error(self, what: str) -> ConfigError:
        return ConfigError(f"{self.field}: {what}")

    def acquire(self) -> OutputDir:
        """Check that the folder can be written and take its lock; returns ``self``.

        Raises
        ------
        ConfigError
            The folder exists and is not a folder, cannot be created, is not writable,
            or another optune run holds its lock. Nothing is left behind then.
        """
        if self.locked:
            return self
        p = self.path
        if not p.name or p.parent == p:
            raise self._error(f"must be a folder below the file system root, got "
                              f"{self.given}")
        if p.exists() and not p.is_dir():
            raise self._error(f"must be a folder, got the file {self.given}")
        self._made = self._make_parents()
        try:
            self._fd = self._lock()
            if p.is_dir() and not (os.access(p, os.W_OK | os.X_OK) and _can_create(p)):
                raise self._error(f"must be a folder optune can write, got {self.given} "
                                  f"(not writable)")
        except BaseException:
            self.release()
            raise
        return self

    def _make_parents(self) -> list[Path]:
        """Create the missing parent folders of :attr:`path`; returns those created."""
        missing: list[Path] = []
        q = self.path.parent
        while not q.exists():
            missing.append(q)
            if q.parent == q:  # pragma: no cover - the root always exists
                break
            q = q.parent
        if not q.is_dir():
            raise self._error(f"cannot create {self.given}: {q} is a file, not a folder")
        made: list[Path] = []
        for d in reversed(missing):
            try:
                os.mkdir(d)
            except FileExistsError:
                if d.is_dir():  # created meanwhile by someone else: not ours to remove
                    continue
                self._rmdirs(made)
                raise self._error(f"cannot create {self.given}: {d} is a file, not a "
                                  f"folder") from None
            except OSError as exc:
                self._rmdirs(made)
                # ENOENT with the parent there: a virtual file system (/proc/x/y)
                why = "not writable" if isinstance(exc, FileNotFoundError) and \
                    d.parent.is_dir() else _reason(exc)
                raise self._error(f"cannot create {self.given}: {why}") from None
            made.append(d)
        return made

    def _lock(self) -> int:
        """Open the lock file and flock it (exclusive, non-blocking); returns the fd."""
        for _ in range(100):
            try:
                fd = os.open(self.lock_file, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except FileNotFoundError:
                if self.path.parent.is_dir():
                    # the folder is there but refuses a new file with ENOENT, as /proc
                    # and other virtual file systems do: it cannot be written
                    raise self._error(f"cannot write in {self.path.parent} (the folder "
                                      f"of {self.given}): not writable") from None
                self._made += self._make_parents()   # removed meanwhile: create it again
                continue
            except OSError as exc:
                raise self._error(f"cannot write in {self.path.parent} (the folder of "
                                  f"{self.given}): {_reason(exc)}") from None
            if fcntl is None:  # pragma: no cover - not POSIX
                return fd
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(fd)
                os.close(fd)
                by = f" (pid {holder})" if holder else ""
                raise self._error(f"{self.given} is in use by another optune run{by}; wait "
                                  f"for it to finish or choose another folder") from None
            except OSError as exc:
                os.close(fd)
                raise self._error(f"cannot lock {self.given} ({self.lock_file.name}): "
                                  f"{_reason(exc)}") from None
            # the holder we waited for may have deleted the file before releasing it:
            # the lock counts only if the file we locked is still the one at the path
            try:
                same = os.path.samestat(os.stat(self.lock_file), os.fstat(fd))
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            return fd
        raise self._error(f"cannot lock {self.given}: its lock file keeps "  # pragma: no cover
                          f"changing")

    def release(self) -> None:
        """Release the lock (deleting the lock file) and remove parents made for nothing.

        The parent folders that :meth:`acquire` created are removed if they are empty,
        i.e. when nothing was published. Safe to call more than once.
        """
        if self._fd >= 0:
            try:
                os.unlink(self.lock_file)  # while still holding the lock (see _lock)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = -1
        self._rmdirs(self._made)
        self._made = []

    @staticmethod
    def _rmdirs(made: Sequence[Path]) -> None:
        for d in reversed(made):
            try:
                d.rmdir()
            except OSError:
                break  # not empty (results or another run's files): keep it and its parents

    def _require_lock(self) -> None:
        if not self.locked:
            raise RuntimeError(f"{self.given}: acquire() the output folder first")

    # ------------------------------------------------------------------ write
    def make(self) -> Path:
        """Create the folder itself (for writers that write into it in place).

        Returns
        -------
        Path
            :attr:`path`.

        Raises
        ------
        ConfigError
            It cannot be created.
        """
        self._require_lock()
        try:
            self.path.mkdir(exist_ok=True)
        except OSError as exc:
            raise self._error(f"cannot create {self.given}: {_reason(exc)}") from None
        self._made = []  # results will live there: keep the parents
        return self.path

    def publish(self, produce: Callable[[Path], Sequence[str]], owned: Sequence[str]
                ) -> list[Path]:
        """Write the results into a temporary folder, then move them into place.

        Parameters
        ----------
        produce : callable
            ``produce(tmp)`` writes the files into the folder ``tmp`` and returns
            their names.
        owned : sequence of str
            Every name this kind of run may write: those in the folder that
            ``produce`` did not write this time (an earlier run's) are deleted.

        Returns
        -------
        list of Path
            The published files, under :attr:`given`.

        Raises
        ------
        ConfigError
            A file cannot be written or moved (the temporary folder is removed).
        """
        self._require_lock()
        out = self.path
        try:
            tmp = _fresh_dir(out.parent, out.name)
        except OSError as exc:
            raise self._error(f"cannot create {self.given}: {_reason(exc)}") from None
        try:
            names = list(produce(tmp))
            for n in names:
                with open(tmp / n, "rb+") as fh:
                    os.fsync(fh.fileno())
            fsync_dir(tmp)
            moved = False
            if not out.exists():
                try:
                    os.rename(tmp, out)
                    moved = True
                except OSError:
                    pass  # created meanwhile by something else: move file by file
            if not moved:
                out.mkdir(exist_ok=True)
                for n in names:
                    os.replace(tmp / n, out / n)
                for n in owned:
                    if n not in names:
                        try:
                            (out / n).unlink()
                        except FileNotFoundError:
                            pass
                fsync_dir(out)
            fsync_dir(out.parent)
            self._made = []
            return [self.given / n for n in names]
        except OSError as exc:
            raise self._error(f"cannot write {self.given}: {_reason(exc)}") from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def _can_create(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (tried: the permission bits do not tell
    for root, nor on a read-only mount or a virtual file system such as /proc)."""
    probe = folder / f".optune-probe-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
    except OSError:
        return False
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:   # pragma: no cover - created a moment ago
        pass
    return True


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _fresh_dir(parent: Path, name: str) -> Path:
    for _ in range(100):
        tmp = parent / f".{name}.tmp-{secrets.token_hex(4)}"
        try:
            tmp.mkdir()
        except FileExistsError:
            continue
        return tmp
    raise OSError(f"cannot create a temporary folder in {parent}")  # pragma: no cover
