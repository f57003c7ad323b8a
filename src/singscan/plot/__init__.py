"""Pictures: map planning, panels, drawing the maps, postures.

``singscan.plot`` was a module before this package; the names it held are still importable
from here (imported on first use), each from the module that now defines it.
"""

from singscan._util.moved import served

#: The module that defines each name ``singscan.plot`` held as a module.
_HOMES = {
    "INSTALL_HINT": "singscan.plot.draw",
    "default_path": "singscan.plot.draw",
    "default_size": "singscan.plot.draw",
    "describe": "singscan.plot.draw",
    "load_arrays": "singscan.sweep.samples_file",
    "plot_maps": "singscan.plot.draw",
    "render": "singscan.plot.draw",
    "require_matplotlib": "singscan.plot.draw",
    "sample_arrays": "singscan.sweep.samples_file",
    "save": "singscan.plot.draw",
    "sweep_arrays": "singscan.plot.draw",
    "swept": "singscan.plot.draw",
    "title": "singscan.plot.draw",
}

__getattr__ = served(__name__, _HOMES)
