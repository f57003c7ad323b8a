"""The compiled kernels' constants are those of the numpy kernels, bit for bit.

:mod:`singscan.kernels.compiled` keeps its own copies of the fdlibm
coefficients of :mod:`singscan.kernels.trig` and of the screen's thresholds of
:mod:`singscan.kernels.screen`: numba freezes module globals into the machine
code it caches on disk, keyed on compiled.py alone, so an import from another
file could leave a stale cache behind when that file changes.  This test ties
the copies to their home instead.  It reads compiled.py's source (no numba
needed), so it runs on the numpy-only suite too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import singscan.kernels.screen as screen
import singscan.kernels.trig as trig

COMPILED = Path(screen.__file__).with_name("compiled.py")


def _module_constants(path: Path) -> dict[str, float]:
    """Names bound to numeric literals at module level (``A = 1.0``, ``A, B = 1.0, 2.0``)."""
    out: dict[str, float] = {}
    for node in ast.parse(path.read_text()).body:
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            names = target.elts if isinstance(target, ast.Tuple) else [target]
            try:
                value = ast.literal_eval(node.value)
            except ValueError:
                continue
            values = value if isinstance(value, tuple) else (value,)
            if len(values) != len(names):
                continue
            for name, v in zip(names, values):
                if isinstance(name, ast.Name) and isinstance(v, (int, float)):
                    out[name.id] = float(v)
    return out


def test_compiled_trig_coefficients_are_the_numpy_ones():
    c = _module_constants(COMPILED)
    assert c["INVPIO2"] == trig._INVPIO2
    assert (c["PIO2_1"], c["PIO2_2"], c["PIO2_3"]) == trig._PIO2
    assert tuple(c[f"S{i}"] for i in range(1, 7)) == trig._SIN
    assert tuple(c[f"C{i}"] for i in range(1, 7)) == trig._COS
    assert c["TRIG_MAX"] == trig._TRIG_MAX


def test_compiled_screen_thresholds_are_the_numpy_ones():
    c = _module_constants(COMPILED)
    assert c["SCREEN_ACCURACY"] == screen.SCREEN_ACCURACY
    assert c["GRAM_ERROR"] == screen.GRAM_ERROR


def test_the_reader_sees_a_changed_copy(tmp_path):
    # The test can fail: a copy off by one ulp is caught.
    text = COMPILED.read_text().replace(
        "S4, S5, S6 = 2.75573137070700676789e-06", "S4, S5, S6 = 2.755731370707007e-06"
    )
    changed = tmp_path / "compiled.py"
    changed.write_text(text)
    assert _module_constants(changed)["S4"] != trig._SIN[3]
    # The π/2 split is exact: its parts sum to π/2 within rounding (an independent check).
    import math

    assert abs(sum(trig._PIO2) - math.pi / 2) < 1e-16
