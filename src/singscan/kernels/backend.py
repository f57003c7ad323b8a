"""Which implementation evaluates the Jacobians: the backend choice.

Backends: ``numba`` (compiled, :mod:`singscan.kernels.compiled`, installed
with the optional extra ``singscan[fast]``), ``numpy`` (vectorised, always
available) and ``pinocchio`` (the reference: a Pinocchio loop and a full
SVD).  ``auto`` is numba when it imports, else numpy.

Every function of :mod:`singscan.kernels` takes ``backend=``; ``None`` means
the documented default: ``$SINGSCAN_BACKEND`` when set, else ``auto``.
There is no global state to set.
"""

from __future__ import annotations

import os
from types import ModuleType

from singscan.exceptions import MissingExtraError, OptionError

#: The values ``backend=`` accepts (besides ``None``).
BACKENDS = ("auto", "numba", "numpy", "pinocchio")
#: The environment variable read when ``backend`` is ``None``.
ENV_VAR = "SINGSCAN_BACKEND"

#: Below this many configurations ``auto`` runs a sweep with numpy: importing
#: numba and loading its compiled code (~0.5 s idle, from the on-disk cache)
#: costs more than it saves (numba ~1.6 M/s, numpy ~0.5 M/s per core: the
#: break-even is ~3·10⁵; bench/startup.py measures both).
NUMBA_MIN_SAMPLES = 300_000

_numba: dict[str, ModuleType | str] = {}


def _numba_without_blas() -> None:
    """Import numba's array support without its BLAS probe.

    On first use numba imports ``numba.np.arraymath``, which imports
    ``scipy.linalg`` (~0.15 s) only to learn whether ``np.dot`` can be compiled.
    The kernels use no BLAS, so the probe is answered "no" (import blocked for
    that one module) unless scipy.linalg is loaded already; a later numba
    function that needs BLAS fails to compile loudly, never silently.
    """
    import sys

    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    key = "scipy.linalg.cython_blas"
    sys.modules[key] = None  # type: ignore[assignment]  # `import` raises ImportError
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get(key, 0) is None:
            del sys.modules[key]


def numba_module() -> ModuleType | None:
    """The compiled kernels module, or ``None`` when numba is not usable.

    Imported once, on first use (numba's import costs ~0.5 s).
    """
    if not _numba:
        try:
            _numba_without_blas()
            import singscan.kernels.compiled as compiled

            _numba["module"] = compiled
        except Exception as exc:  # ImportError, or a broken numba/llvmlite install
            _numba["error"] = f"{type(exc).__name__}: {exc}"
    module = _numba.get("module")
    return module if isinstance(module, ModuleType) else None


def require_numba() -> ModuleType:
    """The compiled kernels module.

    Raises:
        MissingExtraError: numba is not importable (the message names the extra).
    """
    module = numba_module()
    if module is None:
        raise MissingExtraError(
            f"backend numba asked for but numba is not usable "
            f"({_numba.get('error')}): pip install 'singscan[fast]'"
        )
    return module


def requested_backend(backend: str | None = None) -> str:
    """The backend name asked for, ``auto`` unresolved (nothing is imported).

    Args:
        backend: a name of :data:`BACKENDS`, or ``None`` for ``$SINGSCAN_BACKEND``
            (unset or empty: ``auto``).

    Returns:
        One of :data:`BACKENDS`.

    Raises:
        OptionError: not a known name.
    """
    if backend is None:
        name = os.environ.get(ENV_VAR, "auto").strip().lower() or "auto"
        if name not in BACKENDS:
            raise OptionError(f"{ENV_VAR}={name!r}: use one of {', '.join(BACKENDS)}")
        return name
    if backend not in BACKENDS:
        raise OptionError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    return backend


def resolve_backend(backend: str | None = None) -> str:
    """The backend that will run: ``numba``, ``numpy`` or ``pinocchio``.

    Args:
        backend: ``auto``, ``numba``, ``numpy``, ``pinocchio``, or ``None`` for
            ``$SINGSCAN_BACKEND`` (unset or empty: ``auto``).

    Returns:
        The backend name with ``auto`` resolved (numba when importable, else numpy).

    Raises:
        OptionError: ``backend`` (or ``$SINGSCAN_BACKEND``) is not a known name.
        MissingExtraError: numba is asked for but not importable.
    """
    name = requested_backend(backend)
    if name == "auto":
        return "numba" if numba_module() is not None else "numpy"
    if name == "numba":
        require_numba()
    return name


def backend_for(backend: str | None, samples: int, reuse_loaded: bool = False) -> str:
    """The backend a batch job of ``samples`` configurations runs with: as
    :func:`resolve_backend`, except that ``auto`` picks numpy below
    :data:`NUMBA_MIN_SAMPLES` -- where numba's start-up would not pay off.

    Args:
        backend: as in :func:`resolve_backend`.
        samples: configurations the job evaluates (≥ 0).
        reuse_loaded: ``auto`` also picks numba for a small job when numba is
            loaded in this process already (nothing left to pay).  The
            evaluation entry points do this; a sweep does not, so that its
            result depends on its size alone, not on what ran before it.

    Returns:
        ``numba``, ``numpy`` or ``pinocchio``.

    Raises:
        OptionError: an unknown backend name.
        MissingExtraError: numba is asked for but not importable.
    """
    name = backend
    if name is None:
        name = os.environ.get(ENV_VAR, "auto").strip().lower() or "auto"
    if name == "auto" and samples < NUMBA_MIN_SAMPLES:
        if not (reuse_loaded and "module" in _numba):
            return "numpy"
    return resolve_backend(backend)
