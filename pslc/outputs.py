"""Writing what a command produces without losing anything the user has.

* :func:`write_atomic` replaces one file in one step (a temporary file in the same
  folder, flushed to disk, then ``os.replace``): a reader sees the old content or the
  new, never half of it. The file keeps the mode of the file it replaces (a new file
  gets ``0666`` less the umask, as ``open`` would give it); a symlink is written
  through, so its target changes and the link stays a link; a path that is not a
  regular file (a folder, FIFO, device, socket, a dangling or looping link's
  missing parent) is refused with PSL460, as are a missing parent folder and a
  folder that cannot be written.
* :class:`OutputFolder` writes a command's folder of files (``infer -o OUT``) into a
  fresh temporary folder next to ``OUT`` and swaps it in when the run succeeds, under
  an exclusive lock: the folder always holds one run's whole output, and nothing of an
  earlier run into the same folder is left in it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from pathlib import Path

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError

UNWRITABLE = "PSL460"


def _fail(message: str, path: str | Path, help: str) -> ConfigError:
    return ConfigError(Diagnostic(UNWRITABLE, message, path=str(path), help=help))


def current_umask() -> int:
    """The process's umask (read without changing it where the system allows)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def check_folder(folder: Path, what: str = "output") -> None:
    """``folder`` exists, is a folder and can be written; else PSL460."""
    if not folder.exists():
        parent = next((p for p in folder.parents if p.exists()), None)
        if parent is not None and not parent.is_dir():
            raise _fail(f"cannot write {what} under `{parent}`: it is a file, not a folder", folder,
                        "choose a path inside a folder")
        raise _fail(f"cannot write {what}: the folder `{folder}` does not exist", folder,
                    f"create it first (mkdir -p {folder}), or choose another path")
    if not folder.is_dir():
        raise _fail(f"cannot write {what} under `{folder}`: it is a file, not a folder", folder,
                    "choose a path inside a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise _fail(f"cannot write {what} into `{folder}`: permission denied", folder,
                    "choose a folder you can write, or change its permissions")


def resolve_target(path: Path, what: str = "output") -> tuple[Path, int | None]:
    """The file that writing ``path`` changes (through symlinks), and the mode to give
    it (its current mode; ``None`` for a new file). Refuses anything but a regular file."""
    target = path
    if path.is_symlink():
        try:
            target = Path(os.path.realpath(path, strict=True))
        except FileNotFoundError:
            target = Path(os.path.realpath(path))  # a dangling link: create its target
        except OSError as e:
            raise _fail(f"cannot write {what} `{path}`: {e.strerror or e} (a symlink loop?)", path,
                        "fix or remove the symlink") from None
    try:
        st = os.stat(target)
    except FileNotFoundError:
        check_folder(target.parent, what)
        return target, None
    except OSError as e:
        raise _fail(f"cannot write {what} `{path}`: {e.strerror or e}", path,
                    "choose another path") from None
    if stat.S_ISDIR(st.st_mode):
        raise _fail(f"cannot write {what} `{path}`: it is a folder", path, "give a file name")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode)
                or stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
        shown = f"`{path}` (-> `{target}`)" if target != path else f"`{path}`"
        raise _fail(f"cannot write {what} {shown}: it is {kind}, not a regular file", path,
                    "pslc replaces output files in one step and only does so for regular files; "
                    "choose a regular file path")
    check_folder(target.parent, what)
    return target, stat.S_IMODE(st.st_mode)


@contextlib.contextmanager
def atomic_file(path: str | Path, *, what: str = "output"):
    """A binary file handle whose content replaces ``path`` in one step when the ``with``
    block ends without an exception (flushed and ``fsync``-ed, the kept or umask mode,
    then ``os.replace``); on an exception the temporary file goes and ``path`` is left
    as it was. The same rules as :func:`write_atomic` (symlinks written through,
    non-regular targets refused); for writers that stream (``np.savez``, ``torch.save``)."""
    target, mode = resolve_target(Path(path), what)
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except PermissionError:
        raise _fail(f"cannot write {what} into `{target.parent}`: permission denied", path,
                    "choose a folder you can write, or change its permissions") from None
    except OSError as e:
        raise _fail(f"cannot write {what} `{path}`: {e.strerror or e}", path, "choose another path") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode if mode is not None else 0o666 & ~current_umask())
        os.replace(tmp, target)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise _fail(f"cannot write {what} `{path}`: {e.strerror or e}", path,
                        "check the free space and permissions of the folder") from None
        raise


def write_atomic(path: str | Path, content: str | bytes, *, what: str = "output") -> Path:
    """Replace ``path`` by ``content`` in one step; returns the file written (the
    symlink's target where ``path`` is a link). See the module's notes."""
    data = content.encode("utf-8") if isinstance(content, str) else content
    with atomic_file(path, what=what) as fh:
        fh.write(data)
    target, _ = resolve_target(Path(path), what)
    return target


def replace_folder(staging: Path, dest: Path) -> None:
    """Put the finished folder ``staging`` at ``dest`` in one step (``dest``'s earlier
    contents, if any, are moved aside first and removed after): a reader sees the old
    folder or the new one. The caller holds the lock that orders writers."""
    old = None
    if os.path.lexists(dest):
        old = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".old"))
        os.rmdir(old)
        os.replace(dest, old)
    try:
        os.replace(staging, dest)
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def make_parents(path: str | Path, note=None) -> list[Path]:
    """Create the missing folders above ``path`` and say so (``note(text)``, default
    standard error): a typo such as ``/nonexistent/dir`` is visible, not silent."""
    import sys

    missing = []
    for p in Path(path).absolute().parents:
        if p.exists():
            break
        missing.append(p)
    if not missing:
        return []
    top = missing[-1]
    if top.parent.exists() and not top.parent.is_dir():
        raise _fail(f"cannot create `{top}`: `{top.parent}` is a file, not a folder", path,
                    "choose a path inside a folder")
    try:
        Path(path).absolute().parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _fail(f"cannot create the folder `{missing[0]}`: {e.strerror or e}", path,
                    "create it yourself, or choose a folder you can write") from None
    (note or (lambda t: print(t, file=sys.stderr)))(f"note: created the folder `{missing[0]}`")
    return missing


class OutputFolder:
    """A command's output folder, written whole or not at all.

    ``OutputFolder(out)`` checks that ``out``'s parent exists and can be written;
    :meth:`staging` is a fresh temporary folder beside ``out`` to write every file
    into; :meth:`commit` swaps it in under an exclusive lock on ``out``'s parent
    (the earlier contents of ``out`` are removed after the swap), and :meth:`discard`
    (or leaving the ``with`` block by an exception) removes it.
    """

    def __init__(self, out: str | Path, what: str = "output folder"):
        self.out = Path(out)
        self.what = what
        # one stat, not exists() then is_dir(): another run may swap the folder in between
        try:
            is_dir = stat.S_ISDIR(os.stat(self.out).st_mode)
        except FileNotFoundError:
            is_dir = True   # absent (or between the two renames of another run's swap)
        if not is_dir:
            raise _fail(f"{what} `{out}` exists and is not a folder", out, "give a folder path with -o")
        check_folder(self.out.absolute().parent, what)
        self.staging: Path | None = None

    def __enter__(self) -> Path:
        parent = self.out.absolute().parent
        try:
            self.staging = Path(tempfile.mkdtemp(dir=parent, prefix=f".{self.out.name}.", suffix=".new"))
        except OSError as e:
            raise _fail(f"cannot write {self.what} `{self.out}`: {e.strerror or e}", self.out,
                        "choose a folder you can write") from None
        os.chmod(self.staging, 0o777 & ~current_umask())
        return self.staging

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()

    def discard(self) -> None:
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None

    def commit(self) -> None:
        """Swap the staging folder in: ``out`` is this run's files only."""
        assert self.staging is not None
        parent = self.out.absolute().parent
        with exclusive_lock(parent):
            replace_folder(self.staging, self.out.absolute())
            self.staging = None


@contextlib.contextmanager
def exclusive_lock(path: Path):
    """An exclusive advisory lock (``fcntl.flock``) held for the ``with`` block: on a
    folder itself (nothing is left behind), or on a lock file, created if missing (the
    experiment cache's per-key ``.lock-*`` files); a no-op where there is no ``fcntl``."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    if Path(path).is_dir():
        fd = os.open(path, os.O_RDONLY)
    else:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def check_creatable(path: str | Path, what: str = "output") -> None:
    """Fail early (before any work) where ``path`` could not be written later: its
    nearest existing folder is a file, or cannot be written."""
    p = Path(path).absolute()
    if p.exists():
        if p.is_dir() and not os.access(p, os.W_OK | os.X_OK):
            raise _fail(f"cannot write {what} into `{path}`: permission denied", path,
                        "choose a folder you can write, or change its permissions")
        p = p.parent
    base = next((q for q in (p, *p.parents) if q.exists()), None)
    if base is None:  # pragma: no cover - the root always exists
        return
    if not base.is_dir():
        raise _fail(f"cannot write {what} `{path}`: `{base}` is a file, not a folder", path,
                    "choose a path inside a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise _fail(f"cannot write {what} under `{base}`: permission denied", path,
                    "choose a folder you can write, or change its permissions")


def is_own_output(out: Path, marker: str, suffixes: tuple[str, ...] = (".tsv", ".json")) -> bool:
    """Does folder ``out`` hold an earlier run's output only (its ``marker`` file and
    files with these suffixes), so that replacing it loses nothing of the user's?"""
    if not (out / marker).is_file():
        return False
    return all(e.is_file(follow_symlinks=False) and e.name.endswith(suffixes) for e in os.scandir(out))


@contextlib.contextmanager
def output_folder(out: str | Path, marker: str = "summary.json", note=None):
    """Where a command writes its folder of results: a staging folder swapped in at
    the end (:class:`OutputFolder`) when ``out`` is new, empty or an earlier run's
    output only; ``out`` itself (each file still replaced atomically) when it holds
    other files and the user passed ``--force`` to write among them."""
    out = Path(out)
    if out.is_dir() and any(out.iterdir()) and not is_own_output(out, marker):
        yield out
        return
    make_parents(out, note)
    with OutputFolder(out) as staging:
        yield staging
