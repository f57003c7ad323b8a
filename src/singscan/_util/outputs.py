"""Outputs: the check that a file can be written, atomic files, and the standard output.

A sweep that runs for minutes and then cannot save its result loses it, so
every writer (``sweep --out``, ``--plot``, the map files of ``plot``) asks here
first (:func:`check_writable`): the name ends in a suffix the writer knows, it
is not a directory, and a file can be created in its directory.  What can only
fail at the end (a full disk) fails as :class:`OutputError`.  Files are written
under a temporary name and renamed into place (:func:`atomic_path`), so an
interrupted or failed write never leaves a file that looks complete.

Everything the CLI prints goes through :class:`GuardedStream`: a failed write
to stdout (a full disk, a closed pipe) is one :class:`OutputError`, not a
traceback.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

from singscan.exceptions import OptionError, SingscanError


class OutputError(SingscanError):
    """An output (a file, or the standard output) could not be written."""


def _reason(exc: OSError) -> str:
    if exc.errno == errno.EPIPE:
        return "broken pipe (the reader closed it)"
    return exc.strerror or str(exc)


def write_failed(path: str | Path, exc: OSError) -> OutputError:
    """The one-line error for a file that could not be written, its remains removed.

    Args:
        path: the file being written (a partial file there is deleted).
        exc: what the write raised.

    Returns:
        The :class:`OutputError` to raise.
    """
    Path(path).unlink(missing_ok=True)
    return OutputError(f"cannot write {path}: {_reason(exc)}")


def check_writable(
    path: str | Path,
    what: str,
    suffixes: Sequence[str] = (),
    *,
    ignore_case: bool = False,
) -> Path:
    """Refuse an output file name that cannot be written, before any work is done.

    Args:
        path: the file to write.
        what: the name of the argument that gave ``path`` (``out``, ``plot``...),
            named by the error.
        suffixes: the suffixes the writer knows (``(".npz", ".csv")``); empty: any.
        ignore_case: whether ``.PNG`` counts as ``.png`` (the writer must agree).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OptionError: the suffix is not one of ``suffixes``, ``path`` is a
            directory, or no file can be created in its directory (missing,
            not writable, a pseudo file system); ``parameter`` is ``what``.
    """
    p = Path(path)
    suffix = p.suffix.lower() if ignore_case else p.suffix
    if suffixes and suffix not in suffixes:
        raise OptionError(
            f"{{{what}}} must end in {' or '.join(suffixes)}, got {str(path)!r}", parameter=what
        )
    if not p.resolve().parent.is_dir():
        raise OptionError(
            f"cannot write {path}: directory {p.parent} does not exist", parameter=what
        )
    if p.is_dir():
        raise OptionError(f"cannot write {path}: it is a directory", parameter=what)
    if p.exists() and not os.access(p, os.W_OK):
        raise OptionError(f"cannot write {path}: permission denied", parameter=what)
    # Creating a file is the only reliable test (root passes os.access; /proc refuses).
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.resolve().parent)
    except OSError as exc:
        raise OptionError(
            f"cannot write {path}: no file can be created in {p.parent} ({_reason(exc)})",
            parameter=what,
        ) from None
    os.close(fd)
    os.unlink(probe)
    return p


def partial_path(path: str | Path) -> Path:
    """Where an interrupted run writes the file asked for as ``path``.

    ``NAME.partial.EXT`` beside it: the name asked for only ever holds a whole
    result, while what an interrupted sweep covered is kept, under a name that
    says so (``s.npz`` → ``s.partial.npz``; the suffix, which chooses the
    format, is kept).

    Args:
        path: the file name given (``--out``, ``--plot``).

    Returns:
        The name for the partial file.
    """
    p = Path(path)
    return p.with_name(f"{p.stem}.partial{p.suffix}")


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary name for ``path``, renamed to ``path`` when the block succeeds.

    The temporary file is in the same directory and keeps the suffix (writers
    choose the format by it); on any exception, an interrupt included, it is
    removed and ``path`` is untouched.

    Args:
        path: the file to write.

    Yields:
        The temporary path to write to.

    Raises:
        OutputError: the file could not be written or renamed.
    """
    p = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=p.suffix, dir=p.resolve().parent)
        os.close(fd)
        # mkstemp makes the file private; the result gets the usual mode.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {_reason(exc)}") from None
    try:
        yield Path(tmp)
        os.replace(tmp, p)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {_reason(exc)}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


class GuardedStream:
    """A text stream whose write failures are one :class:`OutputError`.

    Args:
        stream: the stream written to (``sys.stdout``).
        name: how the error names it.
    """

    def __init__(self, stream: TextIO, name: str = "the standard output") -> None:
        self.stream = stream
        self.name = name
        self.failed = False

    def _guard(self, call: Any, *args: Any) -> Any:
        if self.failed:  # already reported: drop what follows
            return None
        try:
            return call(*args)
        except OSError as exc:
            self.failed = True
            raise OutputError(f"cannot write to {self.name}: {_reason(exc)}") from None

    def write(self, text: str) -> int:
        """Write ``text``; a failure raises :class:`OutputError` once, later writes are dropped."""
        return int(self._guard(self.stream.write, text) or 0)

    def flush(self) -> None:
        """Flush; a failure raises :class:`OutputError` once."""
        self._guard(self.stream.flush)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)
