"""Robot descriptions as ROS users hold them: xacro files, and the
``robot_description`` text read from standard input.

xacro is expanded by the ``xacro`` package from PyPI (the upstream
``ros/xacro`` processor, pure Python; ``pip install 'singscan[ros]'``), with
``$(find NAME)`` resolved here, without ROS:

1. ``package_paths`` (``--package-path NAME=DIR``), in the order given;
2. ``$ROS_PACKAGE_PATH`` (ROS 1): each directory is searched, a few levels
   deep, for a ``package.xml`` whose ``<name>`` is NAME (or a directory NAME);
3. ``$AMENT_PREFIX_PATH`` (ROS 2): ``PREFIX/share/NAME`` of each prefix.

``package://NAME/...`` URIs name mesh files. singscan never reads a mesh
(Pinocchio builds the kinematic model only), so a ``package://`` file that is
missing, or a package that cannot be found for one, never fails.

Standard input: a URDF (root ``<robot>``) or an MJCF (root ``<mujoco>``),
told apart by the root element, optionally after the ``String value is: ``
prefix that ``ros2 param get`` prints, at most :data:`STDIN_LIMIT` bytes.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

from singscan.exceptions import MissingExtraError, RobotSpecError

#: Largest robot description read from standard input (bytes): a UR5's expanded
#: URDF is ~15 kB, a humanoid's ~200 kB.
STDIN_LIMIT = 16 * 1024 * 1024
#: What ``ros2 param get NODE robot_description`` prints before the value.
ROS2_PARAM_PREFIX = "String value is:"
#: How deep below each ``$ROS_PACKAGE_PATH`` entry a ``package.xml`` is looked for.
_SEARCH_DEPTH = 4
INSTALL_HINT = "pip install 'singscan[ros]'"


def parse_assignments(items: Sequence[str] | Mapping[str, Any] | None, flag: str, sep: str) -> dict:
    """``NAME<sep>VALUE`` strings (or a mapping) as a dict, in order.

    Args:
        items: ``["ur_type:=ur5e", ...]`` (``sep`` ``":="``) or ``["pkg=DIR"]``
            (``sep`` ``"="``); a mapping is taken as it is (values as strings).
        flag: the parameter, for messages (``xacro_args``, ``package_paths``).
        sep: the separator.

    Returns:
        NAME → VALUE (str).

    Raises:
        RobotSpecError: an item without the separator or with an empty name.
    """
    if items is None:
        return {}
    if isinstance(items, Mapping):
        # YAML reads `true` and `0.5` as values; xacro reads text (`true`, not `True`).
        pairs = [
            (str(k), "" if v is None else str(v).lower() if isinstance(v, bool) else str(v))
            for k, v in items.items()
        ]
    else:
        pairs = []
        for item in items:
            name, found, value = str(item).partition(sep)
            if not found:
                value_name = "DIR" if sep == "=" else "VALUE"
                raise RobotSpecError(
                    f"{{{flag}}} takes NAME{sep}{value_name}, got {item!r}", parameter=flag
                )
            pairs.append((name.strip(), value))
    out = {}
    for name, value in pairs:
        if not name:
            raise RobotSpecError(f"{{{flag}}} has an empty NAME", parameter=flag)
        out[name] = value
    return out


def _package_xml_name(path: Path) -> str | None:
    try:
        el = ET.parse(path).getroot().find("name")
    except (ET.ParseError, OSError):
        return None
    return el.text.strip() if el is not None and el.text else None


def _search_ros_path(root: Path, name: str) -> Path | None:
    """A package NAME below ``root`` (a ``package.xml`` naming it, or a directory NAME)."""
    if not root.is_dir():
        return None
    stack = [(root, 0)]
    while stack:
        here, depth = stack.pop()
        manifest = here / "package.xml"
        if manifest.is_file() and (_package_xml_name(manifest) or here.name) == name:
            return here
        if depth < _SEARCH_DEPTH and not manifest.is_file():
            with contextlib.suppress(OSError):
                stack += [
                    (p, depth + 1)
                    for p in sorted(here.iterdir(), reverse=True)
                    if p.is_dir() and not p.name.startswith(".")
                ]
    return None


def find_package(name: str, package_paths: Mapping[str, str | Path]) -> Path | None:
    """The directory of ROS package ``name`` (see the module docstring for the order).

    Args:
        name: the package name.
        package_paths: explicit NAME → directory.

    Returns:
        The package's directory, or None when not found.
    """
    if name in package_paths:
        return Path(package_paths[name])
    for root in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        found = _search_ros_path(Path(root), name)
        if found is not None:
            return found
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        share = Path(prefix) / "share" / name
        if share.is_dir():
            return share
    return None


def _import_xacro() -> Any:
    try:
        import xacro
        import xacro.substitution_args
    except ImportError:
        raise MissingExtraError(
            f"reading xacro files needs the xacro package (the 'ros' extra), "
            f"which is not installed: {INSTALL_HINT}"
        ) from None
    return xacro


@contextlib.contextmanager
def _xacro_session(xacro: Any, path: Path, package_paths: Mapping[str, str | Path]) -> Iterator:
    """xacro's ``$(find)`` bound to :func:`find_package`, its messages held back.

    xacro resolves ``$(find)`` through ``ament_index_python`` (a ROS 2 install)
    and prints warnings on ``sys.stderr``: both are swapped for the time of one
    expansion and restored after it.
    """
    subs = xacro.substitution_args

    def find(name: str) -> str:
        found = find_package(name, package_paths)
        if found is None or not found.is_dir():
            raise _MissingPackage(name, found)
        return str(found.resolve())

    saved_find, saved_stderr = subs._eval_find, sys.stderr
    subs._eval_find = find
    sys.stderr = io.StringIO()
    try:
        yield
    finally:
        subs._eval_find, sys.stderr = saved_find, saved_stderr


class _MissingPackage(Exception):
    """``$(find NAME)`` found no package (raised inside xacro, which wraps it)."""

    def __init__(self, name: str, directory: Path | None) -> None:
        super().__init__(name)
        self.name, self.directory = name, directory


def _missing_package(exc: BaseException | None) -> _MissingPackage | None:
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, _MissingPackage):
            return exc
        inner = getattr(exc, "exc", None)
        exc = inner if isinstance(inner, BaseException) else (exc.__cause__ or exc.__context__)
        seen += 1
    return None


def _xacro_error(xacro: Any, path: Path, exc: BaseException) -> RobotSpecError:
    """One line: the file and, where xacro knows it, the line; xacro's own words."""
    import xml.parsers.expat

    where = str(path)
    files = [f for f in (getattr(xacro, "filestack", None) or []) if f]
    if files and os.path.abspath(files[-1]) != os.path.abspath(path):
        where = f"{files[-1]} (included from {path})"
    missing = _missing_package(exc)
    if missing is not None:
        if missing.directory is not None:
            return RobotSpecError(
                f"{where}: xacro: $(find {missing.name}): {{package_paths}} names "
                f"{missing.directory}, which is not a directory",
                parameter="package_paths",
            )
        return RobotSpecError(
            f"{where}: xacro: $(find {missing.name}): package {missing.name!r} not found "
            f"(give {{package_paths}} {missing.name}=DIR, or set ROS_PACKAGE_PATH or "
            "AMENT_PREFIX_PATH)",
            parameter="package_paths",
        )
    if isinstance(exc, xml.parsers.expat.ExpatError):
        why = xml.parsers.expat.ErrorString(exc.code)
        return RobotSpecError(f"{where}:{exc.lineno}: xacro: malformed XML ({why})")
    text = " ".join(str(exc).split()) or type(exc).__name__
    macros = [m.body.getAttribute("name") for m in (getattr(xacro, "macrostack", None) or [])]
    inside = f" (in macro {', '.join(repr(m) for m in reversed(macros))})" if macros else ""
    return RobotSpecError(f"{where}: xacro: {text}{inside}")


def expand_xacro(
    path: Path,
    args: Mapping[str, str] | None = None,
    package_paths: Mapping[str, str | Path] | None = None,
) -> str:
    """The URDF (or MJCF) text a xacro file expands to.

    Args:
        path: the ``.xacro`` file.
        args: xacro arguments, NAME → value (``ur_type:=ur5e``).
        package_paths: ROS package NAME → directory, for ``$(find NAME)``.

    Returns:
        The expanded XML document.

    Raises:
        RobotSpecError: xacro not installed, a missing file, or anything the
            processor refuses (an undefined argument, a missing package, a
            malformed macro): one line naming the file (and line, when xacro
            gives one).
    """
    from singscan.model.model_files import check_file

    check_file(path, "xacro file")
    xacro = _import_xacro()
    mappings = {str(k): str(v) for k, v in (args or {}).items()}
    try:
        with _xacro_session(xacro, path, package_paths or {}):
            doc = xacro.process_file(str(path.resolve()), mappings=mappings)
            text = doc.toprettyxml(indent="  ")
    except RobotSpecError:
        raise
    except RecursionError:
        raise RobotSpecError(f"{path}: xacro: macros or includes nest without end") from None
    except Exception as exc:  # xacro raises XacroException, KeyError, NameError, …
        raise _xacro_error(xacro, path, exc) from None
    return str(text)


# -- standard input --------------------------------------------------------
def read_stdin(stream: BinaryIO | None = None, limit: int = STDIN_LIMIT) -> str:
    """A robot description read from standard input, as text.

    Args:
        stream: a binary stream (default ``sys.stdin.buffer``).
        limit: most bytes read.

    Returns:
        The XML text, the ``String value is:`` prefix of ``ros2 param get``
        removed.

    Raises:
        RobotSpecError: empty input, more than ``limit`` bytes, or not UTF-8 text.
    """
    if stream is None:
        stream = sys.stdin.buffer
    try:
        data = stream.read(limit + 1)
    except OSError as exc:
        raise RobotSpecError(f"cannot read standard input: {exc.strerror}") from None
    if len(data) > limit:
        raise RobotSpecError(
            f"standard input holds more than {limit // (1024 * 1024)} MiB "
            "(the limit for a robot description): give a file instead"
        )
    if b"\x00" in data:
        raise RobotSpecError("standard input is binary data, not a URDF or MJCF text")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RobotSpecError(
            f"standard input is not UTF-8 text (byte {data[exc.start]:#04x} at offset {exc.start})"
        ) from None
    text = text.strip()
    if text.startswith(ROS2_PARAM_PREFIX):
        text = text[len(ROS2_PARAM_PREFIX) :].strip()
    if not text:
        raise RobotSpecError("standard input is empty: pipe a URDF or MJCF description into `-`")
    return text


_ROOT = re.compile(r"<\s*([A-Za-z_][\w.:-]*)")


def description_kind(text: str, where: str) -> str:
    """``urdf`` or ``mjcf``, from the root element of an XML text.

    Raises:
        RobotSpecError: not XML, or a root other than ``<robot>`` / ``<mujoco>``.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotSpecError(f"{where}: not valid XML ({exc})") from None
    tag = root.tag.rsplit("}", 1)[-1]
    if tag == "robot":
        return "urdf"
    if tag == "mujoco":
        return "mjcf"
    raise RobotSpecError(
        f"{where}: neither a URDF (<robot>) nor an MJCF (<mujoco>) description: root <{tag}>"
    )


@contextlib.contextmanager
def as_file(text: str, where: str, kind: str, directory: Path | None = None) -> Iterator[Path]:
    """``text`` written to a temporary ``.urdf``/``.xml`` file for Pinocchio's
    file parsers; messages that name the temporary file name ``where`` instead.

    Args:
        text: the description; where: its name in messages; kind: urdf or mjcf.
        directory: where the file is written (an MJCF's includes are relative to
            it); default a fresh temporary directory.
    """
    suffix = ".urdf" if kind == "urdf" else ".xml"
    with tempfile.TemporaryDirectory(prefix="singscan-", dir=directory) as tmp:
        path = Path(tmp) / f"description{suffix}"
        path.write_text(text, encoding="utf-8")
        try:
            yield path
        except RobotSpecError as exc:
            raise type(exc)(
                exc.template.replace(str(path), where), parameter=exc.parameter
            ) from None
