"""The aspects section of ``singscan report``: one hook, :func:`aspects_html`."""

from __future__ import annotations

import html

from singscan.aspects.scan import find_aspects
from singscan.aspects.settings import AspectSettings
from singscan.exceptions import SingscanError
from singscan.model.robot import Robot

#: Samples and poses of the report's (quick) aspect count.
REPORT_SETTINGS = AspectSettings(samples=1000, poses=4, starts=64)


def aspects_html(robot: Robot, settings: AspectSettings = REPORT_SETTINGS) -> str:
    """An HTML ``<h2>`` section with the aspect count, the aspects and the verdict.

    Args:
        robot: the robot of the report.
        settings: the aspect search (few samples: ``singscan aspects`` gives more).

    Returns:
        The section (a note instead when the count cannot be made).
    """
    e = html.escape
    try:
        res = find_aspects(robot, settings)
    except SingscanError as exc:  # the rest of the report stands without it
        return f'<h2 id="aspects">Aspects</h2><p>not counted: {e(str(exc))}</p>'
    ev = res.evidence
    rows = "".join(
        f'<tr><td class="num">{a.index}</td><td class="num">{100 * a.volume_fraction:.1f}%</td>'
        f"<td>{'' if a.det_sign is None else ('+' if a.det_sign > 0 else '−')}</td>"
        f"<td>{e(' '.join(f'{v:.3g}' for v in a.representative))}</td></tr>"
        for a in res.aspects
    )
    b = res.branches
    verdict = "" if b is None else f"<p>IK branches: <b>{e(b.verdict)}</b> ({e(b.rests_on)}).</p>"
    return (
        f'<h2 id="aspects">Aspects ({res.count}{"" if res.certain else ", not settled"})</h2>'
        f"<p>Connected singularity-free regions of joint space within the limits: "
        f"{ev.samples} samples joined by {ev.certified} certified walks; proven lower bound "
        f"{ev.lower_bound} ({e(', '.join(ev.separators) or 'none')}). "
        "<code>singscan aspects</code> gives more samples and the full evidence.</p>"
        "<table><tr><th>#</th><th>share</th><th>det J</th><th>representative q</th></tr>"
        f"{rows}</table>{verdict}"
    )
