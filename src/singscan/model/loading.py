"""Loading robots: spec files (planar, DH, URDF, MJCF, xacro, example-robot-data),
URDF/MJCF/xacro files, standard input (``-``), the built-in specs and
example-robot-data names, all through :func:`load_robot`;
:func:`available_robots` lists what can be loaded by name.

A spec is a YAML mapping::

    name: my_arm            # display name (default: the file name)
    type: planar | dh | urdf | mjcf | xacro | example-robot-data
    links: [1.0, 0.5]       # planar: link lengths
    dh: [{a, alpha, d, theta, joint, name}, ...]   # dh: rows, base to tip
    path: arm.urdf          # urdf/mjcf/xacro: relative to the spec
    args: {ur_type: ur5e}   # xacro: its arguments
    package_paths: {ur_description: ../ur_description}  # xacro: $(find NAME), relative to the spec
    robot: ur5              # example-robot-data name
    frame, task, joints, limits, length_scale      # see build_robot
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

import singscan.model.limbs as limbs_mod
from singscan.exceptions import LimbChoiceError, RobotSpecError
from singscan.model.builders import build_robot, dh_model, planar_model
from singscan.model.choices import check_limits, finite_number, frame_and_joints
from singscan.model.model_files import check_file, load_mjcf, load_urdf
from singscan.model.robot import Robot
from singscan.model.ros_input import (
    as_file,
    description_kind,
    expand_xacro,
    parse_assignments,
    read_stdin,
)

SPEC_TYPES = ("planar", "dh", "urdf", "mjcf", "xacro", "example-robot-data")
SPEC_KEYS = {
    "name",
    "type",
    "links",
    "dh",
    "path",
    "robot",
    "frame",
    "task",
    "joints",
    "limits",
    "length_scale",
    "args",
    "package_paths",
}
#: ``ROBOT`` that reads the description from standard input.
STDIN_SOURCE = "-"
BUILTIN_DIR = Path(__file__).parents[1] / "robots"
DEFAULT_ROBOT = "planar_2r"


class AvailableRobots(NamedTuple):
    """What :func:`load_robot` accepts by name."""

    #: built-in spec name → its description (the spec's first comment line)
    builtin: dict[str, str]
    #: example-robot-data robot names
    example_robot_data: list[str]


def _example_robot_data_names() -> list[str]:
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


def builtin_specs() -> dict[str, Path]:
    """Robot specs shipped with singscan, by name.

    Returns:
        Spec name → path of its YAML file, sorted by name.
    """
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.yaml"))}


def available_robots() -> AvailableRobots:
    """The robots :func:`load_robot` knows by name.

    Returns:
        The built-in specs with their descriptions (each spec's first line,
        a comment) and the example-robot-data names.
    """
    builtin = {
        name: path.read_text().splitlines()[0].lstrip("# ").strip()
        for name, path in builtin_specs().items()
    }
    return AvailableRobots(builtin, _example_robot_data_names())


def _load_example_robot_data(name: str) -> pin.Model:
    names = _example_robot_data_names()
    if name not in names:
        raise RobotSpecError(f"unknown example-robot-data robot {name!r} (see `singscan robots`)")
    # Each limb of a robot is built from the same model: load it once, hand out copies.
    return pin.Model(_example_robot_data_model(name))


@functools.lru_cache(maxsize=4)
def _example_robot_data_model(name: str) -> pin.Model:
    from singscan._util.cache import cached, distribution_versions

    # The model is a pure function of the name and the versions the cache key
    # holds, and pickles in ~1 ms (building it: ~10 ms without its geometry).
    key = name.encode() + distribution_versions("example-robot-data-loaders", "example-robot-data")
    return cached("erd-model", key, lambda: _build_example_robot_data(name))


def _build_example_robot_data(name: str) -> pin.Model:
    import example_robot_data
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS[name]
    if getattr(loader, "sdf_filename", "") and not getattr(pin, "WITH_SDFORMAT", False):
        # example-robot-data blames the Pinocchio version; the build lacks SDFormat.
        raise RobotSpecError(
            f"{name!r} is an SDF model and this Pinocchio build has no SDF support "
            "(pinocchio.WITH_SDFORMAT is False)"
        )
    try:
        model = _kinematic_model(loader)
        return model if model is not None else example_robot_data.load(name).model
    except Exception as exc:  # the loaders raise assorted types
        text = str(exc).strip()
        first = text.splitlines()[0] if text else type(exc).__name__
        if "mesh" in text.lower():
            raise RobotSpecError(
                f"example-robot-data could not load {name!r}: a mesh file Pinocchio needs "
                f"is missing from this install ({first})"
            ) from None
        raise RobotSpecError(f"example-robot-data could not load {name!r}: {first}") from None


def _kinematic_model(loader: Any) -> pin.Model | None:
    """The model an example-robot-data loader builds, without its geometry.

    ``example_robot_data.load`` builds a ``RobotWrapper``: the model, and the
    visual and collision geometry, whose meshes take ~0.4 s of a UR5's 0.44 s.
    For a loader that keeps ``RobotLoader``'s own construction (68 of the 72 in
    example-robot-data 5.0.0; not ``human``, ``panda_collision``, ``talos_legs``,
    nor the SDF ones) the same steps are taken on the model alone: its URDF
    (free-flyer root when the loader has one), the SRDF's parameters, the
    free-flyer limits.  ``tests/model/test_loading.py`` compares the two models
    (``pin.Model.__eq__``) on a sample; all 68 were equal when this was written.

    Returns:
        The model, or ``None`` for a loader with its own construction.
    """
    from os.path import join

    from example_robot_data.robots_loader import RobotLoader, getModelPath, readParamsFromSrdf

    if loader.__init__ is not RobotLoader.__init__ or not loader.urdf_filename:
        return None
    urdf = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    root = loader.model_path or getModelPath(urdf, False)
    model = (
        pin.buildModelFromUrdf(join(root, urdf), pin.JointModelFreeFlyer())
        if loader.free_flyer
        else pin.buildModelFromUrdf(join(root, urdf))
    )
    if loader.srdf_filename:
        srdf = join(root, loader.path, loader.srdf_subpath, loader.srdf_filename)
        readParamsFromSrdf(model, srdf, False, loader.has_rotor_parameters, loader.ref_posture)
    if loader.free_flyer:  # as RobotLoader.addFreeFlyerJointLimits
        upper, lower = model.upperPositionLimit, model.lowerPositionLimit
        upper[:7], lower[:7] = 1, -1
        model.upperPositionLimit, model.lowerPositionLimit = upper, lower
    return model


def _load_file_model(path: Path, kind: str) -> pin.Model:
    return load_urdf(path) if kind == "urdf" else load_mjcf(path)


class XacroOptions(NamedTuple):
    """What a xacro source is expanded with (``--xacro-arg``, ``--package-path``)."""

    args: dict[str, str]
    package_paths: dict[str, str]


def _model_from_text(text: str, where: str) -> pin.Model:
    """A model of a URDF or MJCF text (told apart by its root element)."""
    kind = description_kind(text, where)
    with as_file(text, where, kind) as path:
        return _load_file_model(path, kind)


#: The one read of standard input: ``(stream, text)``.
_STDIN_READ: list[tuple[Any, str]] = []


def _stdin_text() -> str:
    # Standard input can be read once: every limb of the robot comes from that read.  The
    # read is kept for that stream only, so a process that is handed another standard
    # input (``main`` called again with a new ``sys.stdin``) reads the new one.
    stream = getattr(sys.stdin, "buffer", None)
    if stream is None:
        raise RobotSpecError("there is no standard input to read the robot `-` from")
    if not (_STDIN_READ and _STDIN_READ[0][0] is stream):
        _STDIN_READ[:] = [(stream, read_stdin(stream))]
    return _STDIN_READ[0][1]


@functools.lru_cache(maxsize=4)
def _xacro_model(path: str, args: tuple, package_paths: tuple, _state: tuple) -> pin.Model:
    text = expand_xacro(Path(path), dict(args), dict(package_paths))
    return _model_from_text(text, path)


def _load_xacro(path: Path, options: XacroOptions) -> pin.Model:
    # Each limb is built from the same expansion: expand once, hand out copies.  The
    # key holds what the expansion reads besides the options: the file's time
    # stamp and the package search path.
    try:
        stamp = os.stat(path).st_mtime_ns
    except OSError:
        stamp = -1  # expand_xacro says what is wrong with the file
    env = tuple(os.environ.get(v, "") for v in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"))
    key = (str(path), tuple(options.args.items()), tuple(options.package_paths.items()))
    return pin.Model(_xacro_model(*key, (stamp, env)))


def _spec_xacro(spec: dict[str, Any], where: str, base: Path, given: XacroOptions) -> XacroOptions:
    """The spec's ``args`` and ``package_paths`` (relative to it), under the given ones."""
    for key in ("args", "package_paths"):
        if spec.get(key) is not None and not isinstance(spec[key], dict):
            raise RobotSpecError(f"{where}: {key!r} must be a mapping of names to values")
    args = parse_assignments(spec.get("args"), "args", ":=")
    paths = {
        k: str((base / v).resolve())
        for k, v in parse_assignments(spec.get("package_paths"), "package_paths", "=").items()
    }
    return XacroOptions({**args, **given.args}, {**paths, **given.package_paths})


def _parse_yaml(path: Path, text: str) -> Any:
    import yaml  # here: a URDF, MJCF or example-robot-data model needs no YAML parser

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise RobotSpecError(f"{path}: malformed YAML{at}") from None


def _read_spec(path: Path) -> dict[str, Any]:
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise RobotSpecError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise RobotSpecError(
            f"{path}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start})"
        ) from None
    from singscan._util.cache import cached, distribution_versions

    # The parsed text is a pure function of the text and PyYAML's version: kept
    # in the on-disk cache, a later run skips importing PyYAML (~15 ms of a
    # small spec's ~17 ms).  A text that fails to parse raises, and is not kept.
    key = distribution_versions("PyYAML") + b"\0" + text.encode()
    spec = cached("spec", key, lambda: _parse_yaml(path, text))
    if not isinstance(spec, dict):
        raise RobotSpecError(f"{path}: a robot spec must be a YAML mapping")
    unknown = sorted(set(spec) - SPEC_KEYS)
    if unknown:
        raise RobotSpecError(
            f"{path}: unknown key{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(unknown)} (allowed: {', '.join(sorted(SPEC_KEYS))})"
        )
    if "type" not in spec:
        raise RobotSpecError(f"{path}: missing key 'type' (one of {', '.join(SPEC_TYPES)})")
    if spec["type"] not in SPEC_TYPES:
        raise RobotSpecError(
            f"{path}: unknown type {spec['type']!r} (one of {', '.join(SPEC_TYPES)})"
        )
    return spec


def _planar_from_spec(spec: dict[str, Any], where: str) -> pin.Model:
    links = spec.get("links")
    if not isinstance(links, list) or not links:
        raise RobotSpecError(f"{where}: 'links' must be a non-empty list of lengths")
    lengths = [finite_number(v, f"{where}: link {k + 1}") for k, v in enumerate(links)]
    for k, ell in enumerate(lengths):
        if ell <= 0:
            raise RobotSpecError(f"{where}: link {k + 1} length must be positive, got {ell}")
    return planar_model(lengths)


def _dh_from_spec(spec: dict[str, Any], where: str) -> pin.Model:
    rows = spec.get("dh")
    if not isinstance(rows, list) or not rows:
        raise RobotSpecError(f"{where}: 'dh' must be a non-empty list of rows")
    parsed = []
    for k, row in enumerate(rows):
        if not isinstance(row, dict):
            raise RobotSpecError(f"{where}: dh row {k + 1} must be a mapping")
        bad = sorted(set(row) - {"a", "alpha", "d", "theta", "joint", "name"})
        if bad:
            raise RobotSpecError(f"{where}: dh row {k + 1}: unknown key {', '.join(bad)}")
        out: dict[str, Any] = {
            key: finite_number(row.get(key, 0.0), f"{where}: dh row {k + 1} {key}")
            for key in ("a", "alpha", "d", "theta")
        }
        joint = row.get("joint", "revolute")
        if joint not in ("revolute", "prismatic"):
            raise RobotSpecError(
                f"{where}: dh row {k + 1}: joint must be revolute or prismatic, got {joint!r}"
            )
        out["joint"] = joint
        if "name" in row:
            out["name"] = str(row["name"])
        parsed.append(out)
    return dh_model(parsed)


def _model_from_spec(
    spec: dict[str, Any], where: str, base: Path, xacro: XacroOptions
) -> pin.Model:
    kind = spec["type"]
    stray = sorted(k for k in ("args", "package_paths") if k in spec and kind != "xacro")
    if stray:
        raise RobotSpecError(f"{where}: {', '.join(stray)} belong to type xacro, not {kind}")
    if kind == "planar":
        return _planar_from_spec(spec, where)
    if kind == "dh":
        return _dh_from_spec(spec, where)
    if kind in ("urdf", "mjcf"):
        if "path" not in spec:
            raise RobotSpecError(f"{where}: type {kind} needs 'path'")
        return _load_file_model((base / str(spec["path"])).resolve(), kind)
    if kind == "xacro":
        if "path" not in spec:
            raise RobotSpecError(f"{where}: type xacro needs 'path'")
        return _load_xacro(
            (base / str(spec["path"])).resolve(), _spec_xacro(spec, where, base, xacro)
        )
    if "robot" not in spec:
        raise RobotSpecError(f"{where}: type example-robot-data needs 'robot'")
    return _load_example_robot_data(str(spec["robot"]))


def _spec_limits(
    model: pin.Model, spec: dict[str, Any], frame: str | None, name: str
) -> dict[str, tuple[float, float]]:
    """The spec's limits by joint name (its ``joints``, or the default joints of its frame)."""
    _, _, ids = frame_and_joints(model, frame, spec.get("joints"), name)
    lim = check_limits(spec["limits"], len(ids), name)
    return {model.names[j]: (float(lo), float(hi)) for j, (lo, hi) in zip(ids, lim)}


def _xacro_stem(path: Path) -> str:
    """``ur5e.urdf.xacro`` → ``ur5e``, the name the expanded URDF would have."""
    stem = path.stem
    return Path(stem).stem if Path(stem).suffix.lower() in (".urdf", ".xml", ".mjcf") else stem


def _resolve_source(src: str, xacro: XacroOptions) -> tuple[pin.Model, str, dict[str, Any]]:
    """The model, display name and spec (empty for bare files) of a source."""
    if src == STDIN_SOURCE:
        return _model_from_text(_stdin_text(), "<stdin>"), "stdin", {}
    path = Path(src)
    suffix = path.suffix.lower()
    builtins = builtin_specs()
    if suffix in (".yaml", ".yml"):
        if path.stem in builtins and not os.path.lexists(path):
            # The README's robots/*.yaml are the built-in specs of a checkout.
            raise RobotSpecError(
                f"robot spec not found: {path} (the built-in spec {path.stem!r} "
                f"is loaded by its name: {path.stem})"
            )
        check_file(path, "robot spec")
        spec = _read_spec(path)
        model = _model_from_spec(spec, src, path.parent, xacro)
        return model, str(spec.get("name", path.stem)), spec
    if suffix == ".xacro":
        return _load_xacro(path, xacro), _xacro_stem(path), {}
    if suffix in (".urdf", ".xml", ".mjcf"):
        return _load_file_model(path, "urdf" if suffix == ".urdf" else "mjcf"), path.stem, {}
    if src in builtins:
        spec = _read_spec(builtins[src])
        model = _model_from_spec(spec, src, builtins[src].parent, xacro)
        return model, str(spec.get("name", src)), spec
    if path.suffix or "/" in src:
        raise RobotSpecError(
            f"cannot load {src!r}: expected a .yaml/.yml spec, a .urdf, .xml (MJCF) "
            "or .xacro file, - (standard input), or a robot name (see `singscan robots`)"
        )
    return _load_example_robot_data(src), src, {"type": "example-robot-data"}


def load_robot(
    source: str | Path | None = None,
    *,
    frame: str | None = None,
    limb: str | None = None,
    task: Any = None,
    joints: Sequence[str] | None = None,
    limits: Sequence[Sequence[float]] | None = None,
    length_scale: float | None = None,
    xacro_args: Sequence[str] | Mapping[str, str] | None = None,
    package_paths: Sequence[str] | Mapping[str, str | Path] | None = None,
    with_torso: bool = False,
) -> Robot:
    """Load a robot by path or name.

    Keyword arguments override the spec's choices.  When ``joints`` is given
    without ``limits``, each listed joint keeps the spec's limit for it (by
    name), the others their model limits.

    Args:
        source: a ``.yaml``/``.yml`` spec, a ``.urdf``, ``.xml``/``.mjcf``
            (MJCF) or ``.xacro`` file, ``"-"`` (a URDF or MJCF on standard
            input, see :mod:`singscan.model.ros_input`), a built-in spec name or an
            example-robot-data name; None is the built-in planar 2R
            (ℓ1 = ℓ2 = 1 m, joints in [-π, π], task ``planar``).
        frame: end-effector frame name; default the spec's, or the end
            effector of the model's only limb.
        limb: one of the limbs :func:`singscan.model.limbs.limbs` finds, by name
            (limbs are named after their end-effector frame).
        task: task name or rows (see :func:`~singscan.model.builders.build_robot`).
        joints: names of the moving joints, in the order of ``q``.
        limits: ``[[lower, upper], ...]`` per moving joint (rad or m).
        length_scale: length units per radian (> 0); default the arm's reach.
        xacro_args: xacro arguments, ``{"ur_type": "ur5e"}`` or
            ``["ur_type:=ur5e"]``; over a spec's ``args``.
        package_paths: ROS package directories for ``$(find NAME)``,
            ``{"NAME": DIR}`` or ``["NAME=DIR"]``; before a spec's
            ``package_paths``, ``$ROS_PACKAGE_PATH`` and ``$AMENT_PREFIX_PATH``.
        with_torso: move the chain an arm shares with another limb (a torso)
            too; by default it is held (:func:`singscan.model.limbs.own_joints`).

    Returns:
        The :class:`~singscan.model.robot.Robot`.

    Raises:
        LimbChoiceError: neither ``frame``, ``limb`` nor the spec picks a frame
            and the model has several limbs (the error lists them).
        RobotSpecError: a missing or malformed file, an unknown name or limb,
            or a choice the model does not have (see ``build_robot``).
    """
    src = DEFAULT_ROBOT if source is None else str(source)
    xacro = XacroOptions(
        parse_assignments(xacro_args, "xacro_args", ":="),
        parse_assignments(package_paths, "package_paths", "="),
    )
    model, name, spec = _resolve_source(src, xacro)
    if (xacro.args or xacro.package_paths) and not (
        Path(src).suffix.lower() == ".xacro" or spec.get("type") == "xacro"
    ):
        raise RobotSpecError(
            f"{{xacro_args}} and {{package_paths}} are for a xacro robot (a .xacro file or a "
            f"spec of type xacro); {src} is not one",
            parameter="xacro_args",
        )
    default_task = "planar" if spec.get("type") == "planar" else "full"
    if limb is not None:
        frame = _limb_frame(model, name, str(limb), frame)
    inherited: dict[str, tuple[float, float]] = {}
    if joints is not None and limits is None and spec.get("limits") is not None:
        # The spec's limits belong to the spec's joints: carry them over by name.
        inherited = _spec_limits(model, spec, frame or spec.get("frame"), name)
        spec = dict(spec, limits=None)
    robot = build_robot(
        model,
        name=name,
        source=src,
        frame=frame if frame is not None else spec.get("frame"),
        task=task if task is not None else spec.get("task"),
        joints=joints if joints is not None else spec.get("joints"),
        limits=limits if limits is not None else spec.get("limits"),
        length_scale=length_scale if length_scale is not None else spec.get("length_scale"),
        default_task=default_task,
        with_torso=with_torso,
    )
    if any(j in inherited for j in robot.joints):
        lim = np.array(
            [inherited.get(j, tuple(robot.limits[k])) for k, j in enumerate(robot.joints)]
        )
        # The length scale stays the one computed from the model's limits.
        robot = dataclasses.replace(robot, limits=lim)
    return robot


def _limb_frame(model: pin.Model, name: str, limb: str, frame: str | None) -> str:
    names = [lb.name for lb in limbs_mod.limbs(model)]
    if limb not in names:
        listed = ", ".join(names) if names else "none found"
        raise RobotSpecError(
            f"{name}: no limb named {limb!r}; {{limb}} takes one of: {listed}", parameter="limb"
        )
    if frame is not None and frame != limb:
        raise RobotSpecError(
            f"{name}: {{limb}} {limb!r} ends at frame {limb!r}, not {frame!r}: give one of them",
            parameter="limb",
        )
    return limb


def load_limbs(
    source: str | Path | None = None,
    *,
    frame: str | None = None,
    limb: str | None = None,
    task: Any = None,
    length_scale: float | None = None,
    xacro_args: Sequence[str] | Mapping[str, str] | None = None,
    package_paths: Sequence[str] | Mapping[str, str | Path] | None = None,
    with_torso: bool = False,
) -> list[Robot]:
    """Every limb of a robot, one :class:`~singscan.model.robot.Robot` each.

    Args:
        source, frame, limb, task, length_scale, xacro_args, package_paths, with_torso: as
            :func:`load_robot` takes them.

    Returns:
        One robot per limb, in model order; a single robot when ``frame``,
        ``limb`` or the spec picks a frame, or when the model has one limb.

    Raises:
        RobotSpecError: as :func:`load_robot` (but never ``LimbChoiceError``).
    """
    common: dict[str, Any] = dict(
        task=task,
        length_scale=length_scale,
        xacro_args=xacro_args,
        package_paths=package_paths,
        with_torso=with_torso,
    )
    try:
        return [load_robot(source, frame=frame, limb=limb, **common)]
    except LimbChoiceError as exc:
        return [load_robot(source, frame=lb.frame, **common) for lb in exc.limbs]
