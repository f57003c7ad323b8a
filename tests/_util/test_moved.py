"""The 0.1.0 module paths keep working for one release (issue 19: packages along the flow).

Independent truth: the list of 0.1.0 top-level modules is written here by hand from the
0.1.0 tree (``git ls-tree 45e0979 src/singscan``), not read from singscan's own table.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import pytest

#: Every top-level module of singscan 0.1.0 except ``__init__``, ``version``,
#: ``exceptions`` and ``defaults``, which stay where they were.
OLD_MODULES = """
aggregation analysis angles builders cache certify checkpoint choices classify dask_contact
describe distance engines euler families flags grouping html_report json_safe kinematics
limb_report limbs loading local_radius maps median metrics model_files multilimb normal_space
options outputs panels path path_clearance path_events path_line path_many path_measures
path_result path_search path_walk plot pools poses posture progress projection radius rank
reach recipe robot ros_input samples_file sampling schema secondorder servo shards signals
singular_set sobol stencil structure sweep sweep_result tally tasks trajectory trajectory_csv
trajectory_table units urdf_order workers
""".split()

#: The modules whose name is now a package's: the package serves the names they held.
BECAME_PACKAGES = {
    "sweep": ["run_chunk", "SweepResult", "SweepSettings", "auto_workers", "resolve_workers"],
    "path": ["check_path", "validate_step", "validate_margin"],
    "plot": ["plot_maps", "render", "save", "load_arrays"],
    "classify": ["classify", "classify_many", "Classification"],
    "singular_set": ["refine", "refine_many", "Refined", "normals"],
    "trajectory": ["Trajectory", "read_trajectory", "open_trajectory"],
    "engines": ["run_sweep", "open_engine", "LocalEngine", "DaskEngine"],
    "sampling": ["make_plan", "Plan"],
}


@pytest.mark.parametrize("old", sorted(set(OLD_MODULES) - set(BECAME_PACKAGES)))
def test_an_old_module_path_is_the_moved_module_itself(old: str) -> None:
    code = (
        "import importlib, warnings, sys\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        f"    mod = importlib.import_module('singscan.{old}')\n"
        "assert mod.__name__ != 'singscan.{old}', mod.__name__\n"
        "assert sys.modules[mod.__name__] is mod\n"
        "assert any(issubclass(x.category, DeprecationWarning) and mod.__name__ in str(x.message)"
        " for x in w), [str(x.message) for x in w]\n"
        "print(mod.__name__)\n"
    ).replace("{old}", old)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    new = out.stdout.strip()
    assert new.startswith("singscan.") and new.count(".") == 2, new  # one package down


def test_an_attribute_set_through_the_old_path_is_seen_through_the_new() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        old = importlib.import_module("singscan.radius")
    new = importlib.import_module("singscan.clearance.radius")
    assert old is new


@pytest.mark.parametrize("old", sorted(BECAME_PACKAGES))
def test_a_module_that_became_a_package_still_serves_its_names(old: str) -> None:
    package = importlib.import_module(f"singscan.{old}")
    assert hasattr(package, "__path__")  # a package now
    for name in BECAME_PACKAGES[old]:
        value = getattr(package, name)
        home = importlib.import_module(value.__module__)
        assert getattr(home, name) is value
        assert value.__module__.startswith("singscan.")


def test_the_top_level_holds_only_the_ground_modules() -> None:
    import pkgutil

    import singscan

    modules = sorted(m.name for m in pkgutil.iter_modules(singscan.__path__) if not m.ispkg)
    assert modules == ["defaults", "exceptions", "version"]


def test_an_unknown_old_name_is_still_an_import_error() -> None:
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("singscan.no_such_module")
