"""The module paths of singscan 0.1.0 before its packages, kept for one release.

Until 0.2, ``import singscan.robot`` (and every other top-level module path of 0.1.0) still
works: a finder on :data:`sys.meta_path` answers the old name with the module itself, now at
its new path (``singscan.model.robot``), and warns with a :class:`DeprecationWarning`.
The old and the new name are the *same* module object, so an attribute set through either is
seen through both.  The eight modules whose name became a package's (``singscan.sweep``,
``singscan.path``, …) are not here: each package serves the names its module held, see its
``__init__``.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import warnings
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:
    from importlib.abc import Loader

#: Old module path (under ``singscan.``) → new one.
MOVED = {
    "aggregation": "sweep.aggregation",
    "analysis": "classify.analysis",
    "angles": "_util.angles",
    "builders": "model.builders",
    "cache": "_util.cache",
    "certify": "singular_set.certify",
    "checkpoint": "engines.checkpoint",
    "choices": "model.choices",
    "dask_contact": "engines.dask_contact",
    "describe": "classify.describe",
    "distance": "clearance.distance",
    "euler": "measures.euler",
    "families": "singular_set.families",
    "flags": "cli.flags",
    "grouping": "singular_set.grouping",
    "html_report": "report.html",
    "json_safe": "_util.json_safe",
    "kinematics": "model.kinematics",
    "limb_report": "report.limbs",
    "limbs": "model.limbs",
    "loading": "model.loading",
    "local_radius": "clearance.local_radius",
    "maps": "plot.plan",
    "median": "_util.median",
    "metrics": "measures.metrics",
    "model_files": "model.model_files",
    "multilimb": "engines.multilimb",
    "normal_space": "singular_set.normal_space",
    "options": "cli.options",
    "outputs": "_util.outputs",
    "panels": "plot.panels",
    "path_clearance": "path.clearance",
    "path_events": "path.events",
    "path_line": "path.line",
    "path_many": "path.many",
    "path_measures": "path.measures",
    "path_result": "path.result",
    "path_search": "path.search",
    "path_walk": "path.walk",
    "pools": "engines.pools",
    "poses": "clearance.poses",
    "posture": "plot.posture",
    "progress": "_util.progress",
    "projection": "singular_set.projection",
    "radius": "clearance.radius",
    "rank": "model.rank",
    "reach": "classify.reach",
    "recipe": "model.recipe",
    "robot": "model.robot",
    "ros_input": "model.ros_input",
    "samples_file": "sweep.samples_file",
    "schema": "report.schema",
    "secondorder": "classify.secondorder",
    "servo": "clearance.servo",
    "shards": "engines.shards",
    "signals": "_util.signals",
    "sobol": "sampling.sobol",
    "stencil": "_util.stencil",
    "structure": "singular_set.structure",
    "sweep_result": "sweep.result",
    "tally": "sweep.tally",
    "tasks": "sweep.tasks",
    "trajectory_csv": "trajectory.csv_rows",
    "trajectory_table": "trajectory.table",
    "units": "_util.units",
    "urdf_order": "model.urdf_order",
    "workers": "engines.workers",
}


class _Alias:
    """Loads an old name as the module at its new path (no code runs twice).

    Plain classes rather than ``importlib.abc``'s: importing that costs every command's
    start-up a few milliseconds.
    """

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} is now {self.new}; the old path goes in singscan 0.2",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module ran under its new name."""


class _Finder:
    """Finds ``singscan.<old>`` for every old path of :data:`MOVED`."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        head, _, old = fullname.partition(".")
        if head != "singscan" or old not in MOVED:
            return None
        loader = cast("Loader", _Alias(f"singscan.{MOVED[old]}"))
        return importlib.machinery.ModuleSpec(fullname, loader)


def served(package: str, homes: Mapping[str, str]) -> Callable[[str], Any]:
    """A package's ``__getattr__`` (PEP 562) serving names from the modules that define them.

    Args:
        package: the package's ``__name__``.
        homes: name → ``"module"`` or ``"module:attribute"`` (the name it has there).

    Returns:
        The function to bind as the package's ``__getattr__``: it imports a name's module
        on first use and keeps the value in the package, so later lookups do not come back.
    """

    def __getattr__(name: str) -> Any:
        home = homes.get(name)
        if home is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, real = home.partition(":")
        value = getattr(importlib.import_module(module), real or name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__


def install() -> None:
    """Put the finder on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
