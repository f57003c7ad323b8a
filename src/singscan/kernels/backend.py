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

from ..exceptions import MissingExtraError, OptionError

#: The values ``backend=`` accepts (besides ``None``).
BACKENDS = ("auto", "numba", "numpy", "pinocchio")
#: The environment variable read when ``backend`` is ``None``.
ENV_VAR = "SINGSCAN_BACKEND"

_numba: dict[str, ModuleType | str] = {}


def numba_module() -> ModuleType | None:
    """The compiled kernels module, or ``None`` when numba is not usable.

    Imported once, on first use (numba's import costs ~0.5 s).
    """
    if not _numba:
        try:
            from . import compiled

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
    if backend is None:
        name = os.environ.get(ENV_VAR, "auto").strip().lower() or "auto"
        if name not in BACKENDS:
            raise OptionError(f"{ENV_VAR}={name!r}: use one of {', '.join(BACKENDS)}")
    elif backend in BACKENDS:
        name = backend
    else:
        raise OptionError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if name == "auto":
        return "numba" if numba_module() is not None else "numpy"
    if name == "numba":
        require_numba()
    return name
