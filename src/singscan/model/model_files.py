"""Robot description files: URDF and MJCF read into a Pinocchio model, with
the checks and repairs Pinocchio's parsers leave out.

Pinocchio (4.1) builds the model; this module first reads the XML itself to
refuse what the parsers accept silently or report badly, and fixes what they
read wrongly:

* a file that is not XML, not a URDF (root ``<robot>``) or not an MJCF (root
  ``<mujoco>``), a missing file, a directory or a symlink loop: one line each;
* URDF inverted limits (``lower > upper``), a zero or non-finite joint axis,
  a ``<mimic>`` of a joint that does not exist: errors, as in a YAML spec;
* URDF ``<mimic joint="a" multiplier="k" offset="c"/>``: built as Pinocchio
  mimic joints (``q = k·q_a + c``, no degree of freedom of their own, their
  Jacobian column folded into the leader's), and the leader's range narrowed
  so that the mimicking joint stays within its own limits;
* MJCF ``<equality><joint joint1="b" joint2="a" polycoef="c k 0 0 0"/>``
  (``q_b = c + k·q_a``): the same mimic joints; other joint equalities
  (a polynomial of degree > 1, no ``joint2``) are refused;
* MJCF ``<include>`` of a file that does not exist: an error (Pinocchio
  ignores it);
* MJCF slide-joint ranges under ``<compiler angle="degree"/>`` (MuJoCo's
  default), which Pinocchio converts as if they were angles: read from the XML;
* urdfdom's diagnostics, printed on the process's stderr by C++ code, are
  captured at the file-descriptor level and folded into the one error line.
"""

from __future__ import annotations

import copy as copy_module
import errno
import math
import os
import stat
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import pinocchio as pin

from singscan.exceptions import RobotSpecError, SingscanError
from singscan.model.urdf_order import mimic_order

#: URDF joint types that move (the others have no axis or limits to check).
_MOVING_URDF = ("revolute", "continuous", "prismatic")


class Mimic(NamedTuple):
    """A joint that follows another: ``q_joint = multiplier · q_leader + offset``."""

    joint: str
    leader: str
    multiplier: float
    offset: float


def check_file(
    path: Path, what: str = "robot file", error: type[SingscanError] = RobotSpecError
) -> None:
    """That ``path`` names a regular file (after following symbolic links).

    Args:
        path: the path; what: how messages name it (``robot file``, ``robot spec``).
        error: the exception type raised (``TrajectoryError`` for a trajectory).

    Raises:
        RobotSpecError: (or ``error``) not found, a symbolic link loop, a directory
            or another kind of file (a FIFO would block the reader), or no
            permission to look.
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise error(f"{what} {path}: symbolic link loop") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise error(f"{what} not found: {path}") from None
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{what} {path} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{what} {path} is not a regular file")


def _parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotSpecError(f"{path}: not valid XML ({exc})") from None
    except OSError as exc:
        raise RobotSpecError(f"cannot read robot file {path}: {exc.strerror}") from None


def _floats(text: str, count: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise RobotSpecError(f"{what} must be {count} numbers, got {text!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise RobotSpecError(f"{what} must be {count} finite numbers, got {text!r}")
    return values


def _attr_float(el: ET.Element, name: str, default: float, what: str) -> float:
    text = el.get(name)
    return default if text is None else _floats(text, 1, f"{what} {name}")[0]


@contextmanager
def _captured_output() -> Iterator[list[str]]:
    """Hold what C++ code writes on file descriptors 1 and 2 (urdfdom logs there).

    Yields a list that holds the captured text once the block exits.
    """
    out: list[str] = []
    saved: list[tuple[int, int]] = []
    with tempfile.TemporaryFile() as sink:
        for fd, stream in ((1, sys.stdout), (2, sys.stderr)):
            try:
                stream.flush()
                saved.append((fd, os.dup(fd)))
                os.dup2(sink.fileno(), fd)
            except (OSError, ValueError, AttributeError):
                continue  # no such descriptor: nothing to capture there
        try:
            yield out
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            out.append(sink.read().decode("utf-8", "replace"))


def _diagnostic(captured: str, exc: Exception) -> str:
    """The one useful sentence of a parser failure."""
    for line in captured.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            return line[len("Error:") :].strip()
    text = str(exc).strip()
    if "message:" in text:  # Pinocchio's own "From file: … message: …" form
        text = text.split("message:", 1)[1].strip()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def _build(path: Path, build: Callable[[], pin.Model]) -> pin.Model:
    try:
        with _captured_output() as captured:
            return build()
    except Exception as exc:
        why = _diagnostic(captured[0] if captured else "", exc)
        raise RobotSpecError(f"{path}: Pinocchio could not build a model ({why})") from None


# -- URDF ------------------------------------------------------------------
def _urdf_checks(path: Path, root: ET.Element) -> list[Mimic]:
    """Refuse what urdfdom accepts silently; the mimic joints of the file."""
    if root.tag != "robot":
        raise RobotSpecError(f"{path}: not a URDF file (root element <{root.tag}>, not <robot>)")
    joints = {j.get("name", ""): j for j in root.findall("joint")}
    mimics = []
    for name, j in joints.items():
        what = f"{path}: joint {name!r}"
        kind = j.get("type", "")
        if kind not in _MOVING_URDF:
            continue
        axis = j.find("axis")
        if axis is not None and axis.get("xyz") is not None:
            xyz = _floats(axis.get("xyz", ""), 3, f"{what} axis xyz")
            if math.hypot(*xyz) < 1e-12:
                raise RobotSpecError(f"{what}: zero axis (<axis xyz={axis.get('xyz')!r}/>)")
        limit = j.find("limit")
        if limit is not None and kind != "continuous":
            lo = _attr_float(limit, "lower", 0.0, f"{what} limit")
            hi = _attr_float(limit, "upper", 0.0, f"{what} limit")
            if lo > hi:
                raise RobotSpecError(f"{what}: limit lower {lo:g} > upper {hi:g}")
        mimic = j.find("mimic")
        if mimic is not None:
            leader = mimic.get("joint", "")
            if leader not in joints:
                raise RobotSpecError(f"{what} mimics {leader!r}, which is not a joint")
            k = _attr_float(mimic, "multiplier", 1.0, f"{what} mimic")
            c = _attr_float(mimic, "offset", 0.0, f"{what} mimic")
            mimics.append(Mimic(name, leader, k, c))
    return mimics


def _narrow_leader_limits(model: pin.Model, path: Path, mimics: list[Mimic], own: dict) -> None:
    """The leader's range narrowed so that each follower stays within its own limits."""
    for m in mimics:
        if m.joint not in own or m.multiplier == 0.0 or not model.existJointName(m.leader):
            continue
        leader = model.joints[model.getJointId(m.leader)]
        if leader.nq != 1:
            continue
        lo, hi = sorted(((own[m.joint][0] - m.offset) / m.multiplier,
                         (own[m.joint][1] - m.offset) / m.multiplier))  # fmt: skip
        i = leader.idx_q
        new_lo = max(float(model.lowerPositionLimit[i]), lo)
        new_hi = min(float(model.upperPositionLimit[i]), hi)
        if not new_lo < new_hi:
            raise RobotSpecError(
                f"{path}: joint {m.joint!r} mimics {m.leader!r} but no value of "
                f"{m.leader!r} keeps both within their limits"
            )
        lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
        lower[i], upper[i] = new_lo, new_hi
        model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def _urdf_own_limits(root: ET.Element) -> dict[str, tuple[float, float]]:
    out = {}
    for j in root.findall("joint"):
        limit = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and limit is not None:
            lo, hi = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
            if lo < hi:
                out[j.get("name", "")] = (lo, hi)
    return out


def load_urdf(path: Path) -> pin.Model:
    """A Pinocchio model of a URDF file, mimic joints included.

    Args:
        path: the ``.urdf`` file.

    Returns:
        The model; a mimicking joint has no configuration of its own.

    Raises:
        RobotSpecError: a missing or unreadable file, XML that is not a URDF,
            inverted limits, a zero axis, a mimic of an unknown joint, or
            anything urdfdom or Pinocchio refuses (one line).
    """
    check_file(path)
    root = _parse_xml(path)
    mimics = _urdf_checks(path, root)
    renamed = mimic_order(root, {m.joint: m.leader for m in mimics})
    if renamed is None:
        model = _build(path, lambda: pin.buildModelFromUrdf(str(path), mimic=bool(mimics)))
    else:
        model = _build_renamed(path, root, renamed)
    _narrow_leader_limits(model, path, mimics, _urdf_own_limits(root))
    return model


def _build_renamed(path: Path, root: ET.Element, renamed: dict[str, str]) -> pin.Model:
    """Build from a copy whose joint names put each mimic leader first; the names put back."""
    copy = copy_module.deepcopy(root)
    for j in copy.findall("joint"):
        j.set("name", renamed.get(j.get("name", ""), j.get("name", "")))
        mimic = j.find("mimic")
        if mimic is not None:
            mimic.set("joint", renamed.get(mimic.get("joint", ""), mimic.get("joint", "")))
    with tempfile.TemporaryDirectory(prefix="singscan-urdf-") as tmp:
        file = Path(tmp) / path.name
        ET.ElementTree(copy).write(file, encoding="utf-8", xml_declaration=True)
        model = _build(path, lambda: pin.buildModelFromUrdf(str(file), mimic=True))
    back = {new: old for old, new in renamed.items()}
    for i, name in enumerate(model.names):
        model.names[i] = back.get(name, name)
    for i, frame in enumerate(model.frames):
        if frame.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT) and frame.name in back:
            frame.name = back[frame.name]
            model.frames[i] = frame
    return model


# -- MJCF ------------------------------------------------------------------
def _mjcf_includes(path: Path, root: ET.Element) -> None:
    for inc in root.iter("include"):
        name = inc.get("file")
        if not name:
            raise RobotSpecError(f"{path}: <include> without a file")
        target = path.parent / name
        if not target.is_file():
            raise RobotSpecError(f"{path}: included file not found: {target}")


def _mjcf_mimics(path: Path, root: ET.Element) -> list[Mimic]:
    mimics = []
    for eq in root.iter("equality"):
        for el in eq.findall("joint"):
            if el.get("active", "true") == "false":
                continue
            follower, leader = el.get("joint1"), el.get("joint2")
            coef = _floats(el.get("polycoef", "0 1 0 0 0"), 5, f"{path}: equality polycoef")
            if not follower or not leader or any(c != 0.0 for c in coef[2:]):
                raise RobotSpecError(
                    f"{path}: joint equality {follower!r} = f({leader!r}) is not supported "
                    "(only joint1 = c0 + c1·joint2)"
                )
            mimics.append(Mimic(follower, leader, coef[1], coef[0]))
    return mimics


def _angle_in_degrees(root: ET.Element) -> bool:
    angle = "degree"  # MuJoCo's default
    for comp in root.iter("compiler"):
        angle = comp.get("angle", angle)
    return angle != "radian"


def _slide_ranges(root: ET.Element) -> dict[str, tuple[float, float]]:
    out = {}
    for j in root.iter("joint"):
        if j.get("type") == "slide" and j.get("name") and j.get("range") is not None:
            lo, hi = _floats(j.get("range", ""), 2, f"slide joint {j.get('name')!r} range")
            out[j.get("name", "")] = (lo, hi)
    return out


def _mjcf_own_limits(root: ET.Element) -> dict[str, tuple[float, float]]:
    """Explicit joint ranges in rad (hinge) or length units (slide)."""
    scale = math.pi / 180.0 if _angle_in_degrees(root) else 1.0
    out = {}
    for j in root.iter("joint"):
        kind, name, text = j.get("type", "hinge"), j.get("name"), j.get("range")
        if name and text is not None and kind in ("hinge", "slide"):
            lo, hi = _floats(text, 2, f"joint {name!r} range")
            k = scale if kind == "hinge" else 1.0
            if lo < hi:
                out[name] = (lo * k, hi * k)
    return out


def _fix_slide_ranges(model: pin.Model, root: ET.Element) -> None:
    """Slide ranges are lengths; Pinocchio 4.1 converts them like angles."""
    if not _angle_in_degrees(root):
        return
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for name, (lo, hi) in _slide_ranges(root).items():
        if model.existJointName(name):
            i = model.joints[model.getJointId(name)].idx_q
            lower[i], upper[i] = lo, hi
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def _apply_mimics(model: pin.Model, path: Path, mimics: list[Mimic]) -> pin.Model:
    for m in mimics:
        for name in (m.joint, m.leader):
            if not model.existJointName(name):
                raise RobotSpecError(f"{path}: joint equality names unknown joint {name!r}")
        try:
            model = pin.transformJointIntoMimic(
                model, model.getJointId(m.leader), model.getJointId(m.joint),
                m.multiplier, m.offset,
            )  # fmt: skip
        except Exception as exc:
            why = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
            raise RobotSpecError(
                f"{path}: joint {m.joint!r} cannot follow {m.leader!r} ({why})"
            ) from None
    return model


def load_mjcf(path: Path) -> pin.Model:
    """A Pinocchio model of an MJCF (MuJoCo XML) file.

    Args:
        path: the MJCF file.

    Returns:
        The model, with slide ranges in the file's length unit and linear
        joint equalities as mimic joints.

    Raises:
        RobotSpecError: a missing or unreadable file, XML that is not MJCF, a
            missing ``<include>``, a joint equality that is not linear, or
            anything Pinocchio refuses (one line).
    """
    check_file(path)
    root = _parse_xml(path)
    if root.tag != "mujoco":
        hint = " (a URDF file? name it .urdf)" if root.tag == "robot" else ""
        raise RobotSpecError(
            f"{path}: not an MJCF (MuJoCo) file: root element <{root.tag}>, not <mujoco>{hint}"
        )
    _mjcf_includes(path, root)
    mimics = _mjcf_mimics(path, root)
    model = _build(path, lambda: pin.buildModelFromMJCF(str(path)))
    _fix_slide_ranges(model, root)
    model = _apply_mimics(model, path, mimics)
    _narrow_leader_limits(model, path, mimics, _mjcf_own_limits(root))
    return model
