"""How the CLI spells each library parameter as a flag.

The library names the parameter at fault in its errors (``band must be in
(0, 1)``, with ``SingscanError.parameter == "band"``); :func:`error_message`
renders such an error with flags (``--band must be in (0, 1)``) through the
one table :data:`FLAGS`.
"""

from __future__ import annotations

from singscan.exceptions import SingscanError

#: How the CLI spells a library parameter: ``SingscanError.parameter`` -> flag.
FLAGS = {
    "tol": "--tol",
    "kappa": "--kappa",
    "euler": "--euler",
    "gimbal_tol": "--gimbal-tol",
    "band": "--band",
    "classify_max": "--classify-max",
    "workers": "--workers",
    "samples": "--samples",
    "grid": "--grid",
    "method": "--method",
    "seed": "--seed",
    "joints": "--joints",
    "limb": "--limb",
    "step": "--step",
    "margin": "--margin",
    "out": "--out",
    "plot": "--plot",
    "size": "--size",
    "metric": "--metric",
    "kind": "--kind",
    "projection": "--projection",
    "dpi": "--dpi",
    "scheduler": "--scheduler",
    "shard": "--shard",
    "checkpoint_dir": "--checkpoint",
    "stop_deg": "--stop-deg",
    "slow_deg": "--slow-deg",
    "quantile": "--quantile",
    "starts": "--starts",
    "xacro_args": "--xacro-arg",
    "package_paths": "--package-path",
    "neighbours": "--neighbours",
    "min_share": "--min-share",
    "poses": "--poses",
}
#: Parameters a command spells its own way (``plot --from`` is ``load_arrays(path)``).
COMMAND_FLAGS = {"plot": {"path": "--from"}}


def error_message(exc: SingscanError, command: str | None = None) -> str:
    """The library error as the CLI shows it: parameters spelled as flags.

    Args:
        exc: the error (its ``parameter`` and ``{name}`` placeholders, if any).
        command: the subcommand that ran, for names it spells its own way.

    Returns:
        The message, e.g. ``--band must be in (0, 1), got 2.0``.
    """
    return exc.render({**FLAGS, **COMMAND_FLAGS.get(command or "", {})})
