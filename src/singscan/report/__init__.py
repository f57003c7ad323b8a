"""Presenting results: rich tables for people, strict JSON for machines.

One module per renderer: :mod:`~singscan.report.check`,
:mod:`~singscan.report.sweep`, :mod:`~singscan.report.path`,
:mod:`~singscan.report.info` (also ``robots``), sharing
:mod:`~singscan.report.format`.  The JSON helpers (:func:`dumps`,
:func:`json_safe`) and the ``.npz`` sample file (:func:`write_samples`) live in
``singscan._util.json_safe`` and :mod:`singscan.sweep.samples_file`; they are
re-exported here, where the commands take them from.
"""

from singscan._util.moved import served

#: The module that defines each name (imported on first use: a ``--json`` run
#: never loads the rich tables of the others).
_HOMES = {
    "dumps": "singscan._util.json_safe",
    "json_safe": "singscan._util.json_safe",
    "explain_lines": "singscan.report.check",
    "render_check": "singscan.report.check",
    "CLASS_STYLE": "singscan.report.format",
    "fmt": "singscan.report.format",
    "vec": "singscan.report.format",
    "end_effectors_json": "singscan.report.info",
    "end_effectors_line": "singscan.report.info",
    "info_json": "singscan.report.info",
    "render_info": "singscan.report.info",
    "render_robots": "singscan.report.info",
    "KIND_STYLE": "singscan.report.path",
    "WAYPOINT_BLOCK": "singscan.report.path",
    "render_path": "singscan.report.path",
    "write_path_json": "singscan.report.path",
    "render_sweep": "singscan.report.sweep",
    "SAMPLES_SCHEMA": "singscan.sweep.samples_file",
    "sample_arrays": "singscan.sweep.samples_file",
    "write_samples": "singscan.sweep.samples_file",
}

__getattr__ = served(__name__, _HOMES)

__all__ = [
    "CLASS_STYLE",
    "KIND_STYLE",
    "SAMPLES_SCHEMA",
    "WAYPOINT_BLOCK",
    "dumps",
    "end_effectors_json",
    "end_effectors_line",
    "explain_lines",
    "fmt",
    "info_json",
    "json_safe",
    "render_check",
    "render_info",
    "render_path",
    "render_robots",
    "render_sweep",
    "sample_arrays",
    "vec",
    "write_path_json",
    "write_samples",
]
