"""Output files: the one check that a file can be written, made before any work.

A sweep that runs for minutes and then cannot save its result loses it, so
every writer (``sweep --out``, ``--plot``, the map files of ``plot``) asks here
first: the name ends in a suffix the writer knows, and its directory exists.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .exceptions import OptionError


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
        OptionError: the suffix is not one of ``suffixes``, or the directory
            of ``path`` does not exist (``parameter`` is ``what``).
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
    return p
