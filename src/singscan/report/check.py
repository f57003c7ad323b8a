"""The ``check`` renderer: the verdict panel, the numbers behind it, the probe's evidence."""

from __future__ import annotations

from rich.console import Console
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from singscan.classify.analysis import Analysis
from singscan.report.format import CLASS_STYLE, fmt, q_text, q_vec, vec

__all__ = ["explain_lines", "render_check"]


def explain_lines(a: Analysis, deg: bool = False) -> list[str]:
    """The probe's evidence in a few sentences a person can check (``check --explain``)."""
    c = a.classification
    if not c.singular:
        return ["regular: the Jacobian has its generic rank, nothing to probe"]
    L, r = a.robot.length_scale, a.robot
    lin = [i for i, row in enumerate(r.task) if not row.startswith("w")]
    lines = []
    if c.method == "second-order":
        lines.append(
            "second order: every direction u of the lost subspace has λ_max(H_u) > 0, so the "
            "self-motions of q alone move the end effector to both sides"
        )
    for k, t in enumerate(c.evidence):
        d = t.direction
        name = f"u{k + 1} = {vec(d.u)}" + (f" ({t.words})" if t.words else "")
        lines.append(f"{name}: λ_max(H_u) = {d.lambda_max:.2g}, λ_min(H_u) = {d.lambda_min:.2g}")
        for sd in t.sides:
            a0 = sd.attempts[0]
            sign = "+" if sd.sign > 0 else "−"
            size = ", ".join(f"{x.epsilon:.2g}" for x in sd.attempts)
            size += f" (largest ×L = {a0.epsilon * L:.2g} length units)" if lin else ""
            reached = [x for x in sd.attempts if x.witness is not None]
            if reached:
                w = reached[-1]
                assert w.witness is not None
                text = (
                    f"  {sign}ε·u{k + 1} for ε = {size}: reached"
                    + ("" if len(reached) == len(sd.attempts) else " only at some ε")
                    + f"; at ε = {w.epsilon:.2g} by q = {q_vec(w.witness, r, deg)} "
                    f"(residual {w.residual:.1g})"
                )
            else:
                ratio = min(x.residual / x.epsilon for x in sd.attempts)
                text = (
                    f"  {sign}ε·u{k + 1} for ε = {size}: NOT reached from {a0.starts} "
                    f"starts (best residuals {', '.join(f'{x.residual:.1g}' for x in sd.attempts)}"
                    f", at least {ratio:.2g}·ε)"
                )
            lines.append(text)
    lines.append(
        "certain: the verdict holds at every ε and every residual is clear"
        if c.certain
        else "UNCERTAIN: see the reason above"
    )
    return lines


def render_check(a: Analysis, console: Console, deg: bool = False, explain: bool = False) -> None:
    """The ``check`` panel: verdict first, then the numbers behind it."""
    c = a.classification
    head = Text()
    head.append(f"{c.kind.upper()}", style=CLASS_STYLE[c.kind])
    head.append(f"  rank {a.rank} of generic {a.generic_rank}")
    if not c.certain:
        head.append("  (UNCERTAIN)", style="bold yellow")
    head.append("\n" + c.reason + "\n")
    # Algorithmic singularities, stated apart so they are never mistaken for kinematic ones.
    e = a.euler
    if e.gimbal_lock:
        head.append(
            f"representation: GIMBAL LOCK in {e.convention} Euler angles "
            f"(|det T| = {abs(e.det_T):.2g} < {a.settings.gimbal_tol:g})"
            f"{' — the mechanism itself is regular' if not a.singular else ''}\n",
            style="bold yellow",
        )
    else:
        head.append(
            f"representation: {e.convention} Euler angles regular (det T = {e.det_T:.3g})\n"
        )
    if a.ill_conditioned:
        head.append(
            f"numerics: ILL-CONDITIONED for pseudoinverse IK (κ = "
            f"{fmt(a.condition_number)} > {a.settings.kappa:g}); use damping "
            f"λ = {a.damping:.3g}\n",
            style="bold yellow",
        )
    else:
        head.append(
            f"numerics: well conditioned (κ = {fmt(a.condition_number)} ≤ {a.settings.kappa:g})\n"
        )
    if a.outside_limits:
        # The boundary test searches within the limits: say it when q is not.
        head.append(
            "q is OUTSIDE the joint limits: the boundary/interior verdict "
            "considers configurations within the limits only\n",
            style="bold yellow",
        )
    r = a.robot
    title = f"{r.name} · frame {r.frame} · task {' '.join(r.task)}"
    head.rstrip()
    console.print(Panel(head, title=title, expand=False))

    t = Table(show_header=False, box=None, padding=(0, 2))
    t.add_column(style="cyan")
    t.add_column()
    t.add_row("q" + (" (deg)" if deg else ""), q_text(r, a.q, deg))
    t.add_row("singular values", vec(a.singular_values, 4))
    t.add_row("σ_min (σ_rg)", fmt(a.sigma_min))
    t.add_row("condition number κ", fmt(a.condition_number))
    t.add_row("manipulability w", fmt(a.manipulability))
    t.add_row("‖J⁺‖₂ = 1/σ_rg", fmt(a.pinv_norm))
    t.add_row("‖J⁺‖₂ truncated 1/σ_r", fmt(a.pinv_truncated_norm))
    t.add_row("DLS damping λ", f"{a.damping:.3g}  → damped norm {fmt(a.damped_norm)}")
    t.add_row(f"Euler {e.convention} (rad)", vec(e.angles, 4))
    t.add_row("position", vec(a.position, 4))
    for k, u in enumerate(c.lost_directions):
        t.add_row("lost direction" + (f" {k + 1}" if len(c.lost_directions) > 1 else ""), vec(u))
    for k in range(a.null_space.shape[1]):
        t.add_row(
            "null space" + (f" {k + 1}" if a.null_space.shape[1] > 1 else ""),
            vec(a.null_space[:, k]),
        )
    t.add_row(
        "length scale L",
        f"{r.length_scale:.4g} length units per radian (linear rows "
        "divided by L, prismatic columns multiplied by L)",
    )
    console.print(t)
    if explain:
        console.print(Text("evidence", style="bold"))
        for line in explain_lines(a, deg):
            console.print(Text(line))
