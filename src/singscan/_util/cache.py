"""An on-disk cache of results that are pure functions of their inputs (a
robot model loaded by name, a model's generic rank), so that later runs skip
recomputing them.

Entries live in the user cache directory (``platformdirs.user_cache_dir``,
e.g. ``~/.cache/singscan`` on Linux), or in ``$SINGSCAN_CACHE_DIR``; setting
``SINGSCAN_CACHE=0`` (or ``off``/``no``/``false``) disables the cache.  Each
entry is one file named by the SHA-256 of its key, which always includes the
versions of singscan, Pinocchio and :data:`FORMAT`, so an upgrade never reads
an old entry.  The cache is only an accelerator: an entry that cannot be read
(corrupt, truncated, from another build) is ignored and recomputed, and a
directory that cannot be written is skipped silently.  Writes go to a
temporary file renamed into place, so concurrent runs never see half an entry.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

#: Bumped when the layout of an entry changes.
FORMAT = 1
#: Disables the cache when set to one of :data:`OFF`.
ENV_SWITCH = "SINGSCAN_CACHE"
#: Overrides the cache directory.
ENV_DIR = "SINGSCAN_CACHE_DIR"
OFF = ("0", "off", "no", "false")

T = TypeVar("T")


def directory() -> Path | None:
    """The cache directory, or ``None`` when the cache is disabled.

    Returns:
        ``$SINGSCAN_CACHE_DIR`` when set, else the platform's user cache
        directory for singscan (not created here).
    """
    if os.environ.get(ENV_SWITCH, "").strip().lower() in OFF:
        return None
    custom = os.environ.get(ENV_DIR, "").strip()
    if custom:
        return Path(custom)
    try:
        from platformdirs import user_cache_dir
    except ImportError:  # a stripped install: no cache rather than no tool
        return None
    return Path(user_cache_dir("singscan", appauthor=False))


@cache
def _versions() -> tuple[str, ...]:
    import pinocchio

    from singscan.version import __version__

    return (str(FORMAT), __version__, str(getattr(pinocchio, "__version__", "?")))


@cache
def source_digest() -> str:
    """A digest of singscan's own source files (path, size, modification time).

    For entries that depend on singscan's code beyond its version (verdicts of
    the reachability probe): an edited source file, in a checkout or an
    install, changes the digest, so such entries are never read by other code.
    One ``stat`` per module, ~1 ms.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        try:
            st = path.stat()
        except OSError:
            continue
        h.update(f"{path.relative_to(root)}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
    return h.hexdigest()


def distribution_versions(*names: str) -> bytes:
    """The installed versions of the distributions ``names``, as key bytes
    (``?`` for one that is not installed).

    Read from the names of their ``NAME-VERSION.dist-info`` directories on
    ``sys.path`` (one directory listing per path entry); where that is not
    conclusive (an ``.egg-info`` install, or two ``.dist-info`` of one name in a
    directory), from :mod:`importlib.metadata`, whose import and scan cost
    ~15 ms of every command.
    """
    listed = _dist_info_versions()
    out = []
    for name in names:
        version = listed.get(_normalized(name))
        if version is None:
            return _metadata_versions(*names)
        out.append(version)
    return repr(out).encode()


def _normalized(name: str) -> str:
    """A distribution name as it appears in ``.dist-info`` directory names (PEP 503/427)."""
    return "_".join(name.lower().replace(".", "-").replace("_", "-").split("-"))


def _dist_info_versions() -> dict[str, str | None]:
    """Normalized distribution name → its version, from the first ``sys.path``
    entry that holds it (import order); ``None`` where that entry is not
    conclusive (an ``.egg-info``, or two ``.dist-info`` of one name)."""
    import sys

    seen: dict[str, str | None] = {}
    for entry in sys.path:
        try:
            items = os.listdir(entry or ".")
        except OSError:
            continue
        here: dict[str, list[str]] = {}
        for item in items:
            stem, dot, kind = item.rpartition(".")
            if not dot or kind not in ("dist-info", "egg-info") or "-" not in stem:
                continue
            name, _, version = stem.partition("-")
            here.setdefault(_normalized(name), []).append(version if kind == "dist-info" else "")
        for key, versions in here.items():
            if key not in seen:
                seen[key] = versions[0] if len(versions) == 1 and versions[0] else None
    return seen


def _metadata_versions(*names: str) -> bytes:
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for name in names:
        try:
            out.append(version(name))
        except PackageNotFoundError:
            out.append("?")
    return repr(out).encode()


def entry_path(kind: str, key: bytes) -> Path | None:
    """Where the entry ``(kind, key)`` lives, or ``None`` when the cache is off."""
    root = directory()
    if root is None:
        return None
    digest = hashlib.sha256(repr((_versions(), kind)).encode() + b"\0" + key).hexdigest()
    return root / f"{kind}-{digest[:32]}.pickle"


def load(kind: str, key: bytes) -> Any | None:
    """The cached value of ``(kind, key)``, or ``None`` (absent, unreadable, off)."""
    path = entry_path(kind, key)
    if path is None:
        return None
    try:
        with open(path, "rb") as fh:
            stored_key, value = pickle.load(fh)
    except Exception:  # absent, corrupt or from an incompatible build: recompute
        return None
    return value if stored_key == key else None


def store(kind: str, key: bytes, value: Any) -> bool:
    """Keep ``value`` for ``(kind, key)``; ``False`` when it could not be written."""
    path = entry_path(kind, key)
    if path is None:
        return False
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".pickle")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump((key, value), fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        return True
    except Exception:  # read-only home, full disk, unpicklable value: run uncached
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        return False


def cached(kind: str, key: bytes, compute: Callable[[], T]) -> T:
    """``compute()``, or its value from an earlier run with the same key.

    Args:
        kind: a short name of what is cached (part of the file name).
        key: bytes that determine the value completely.
        compute: computes the value (must be picklable to be kept).

    Returns:
        The value.
    """
    value = load(kind, key)
    if value is None:
        value = compute()
        store(kind, key, value)
    return value
