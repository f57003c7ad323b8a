"""Check every singular family of the example-robot-data catalogue independently.

``bench/catalogue.py --save DIR`` keeps one JSON per robot (``DIR/NAME.json``: each
limb's ``singscan.sweep/1`` result).  This script re-derives, for every family there,
whether the configurations it names are singular, with nothing of singscan's analysis:
no ``singscan.singular_set``, ``classify``, ``kernels`` or ``sweep``.  singscan is used
only to load the Pinocchio model of a limb (``load_robot``: the model, the end frame,
the moving joints' velocity indices, the limits, the task rows and the length scale);
the Jacobian is Pinocchio's ``computeFrameJacobian`` in ``LOCAL_WORLD_ALIGNED``, its
task rows with the position rows divided by the length scale, and the singular values
are NumPy's.  A configuration is singular when σ_r / max(σ_1, 1) < 1e-5, where r is the
limb's generic rank, estimated here (the largest numerical rank over random draws), not
read from the result.

Per family, by what it publishes:

* fixed-joints family (as many fixed values as the certificate's codimension, or
  more): the fixed joints hold their values, the others are drawn uniformly within the
  limits; every draw must be singular;
* fixed values and a further condition (fewer fixed values than the codimension, "… and
  a surface in …"): from such draws, scipy's Powell minimises the σ-ratio moving the
  fixed joints and the certificate's defining joints (within the limits and 0.6 rad of
  the start); at least 4 draws must land singular and at least 75 % of those keep every
  fixed value within 0.02 rad (wrapped for a revolute joint): the fixed values are then
  part of the set, not an accident of where the sweep's points lay;
* surface (no fixed value): the example configurations the result gives must be
  singular; without one the family has no witness (said so, neither pass nor fail).

Every family's examples are checked by plain SVD too, and every published fixed value
must lie within its joint's limits; a value printed as ±π on a joint whose limits are
both within 1e-6 of ±π is reported with its distance outside instead of failing.

The loaded limb must match the one the result was computed for (joints, task, length
scale and limits); a mismatch fails the limb, as then nothing here would be evidence.

Usage::

    python bench/verify_catalogue.py --save DIR [--robots NAME ...] [--draws N]

One line per family (robot · limb · label · verdict), progress per robot, a summary;
exit status 1 when any family fails.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import zlib
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

#: σ_r / max(σ_1, 1) below this is singular (the catalogue tests' threshold).
TOL = 1e-5
#: Relative threshold of the numerical rank used to estimate the generic rank.
RANK_TOL = 1e-6
#: Random draws over which the generic rank is the largest numerical rank seen.
RANK_DRAWS = 32
#: A fixed value "holds" when a projection leaves it within this (rad or m).
HOLD = 0.02
#: The projection stays within this of its start on every moving joint.
STEP = 0.6
#: scipy's evaluation budget per projection: enough to land, small enough to finish.
MAXFEV = 3000
#: A further-condition family passes with this many landings and this share held.
MIN_LANDED = 4
MIN_HELD_SHARE = 0.75
#: Limits this close to ±π are a full turn, where ±π may be printed for the other end.
PI_TOL = 1e-6
#: Rounding slack on limits (a value printed at a limit is inside).
EDGE = 1e-9
#: Marks a finding outside the verdict (see :func:`depends_only`).
WARN = "WARN depends-on"
ROWS = ("x", "y", "z", "wx", "wy", "wz")


class Limb:
    """One limb's Pinocchio model and the independent σ-ratio on it."""

    def __init__(self, robot):
        self.robot = robot
        self.n = robot.n
        self.lo = np.asarray(robot.limits, dtype=float)[:, 0]
        self.hi = np.asarray(robot.limits, dtype=float)[:, 1]
        self.data = robot.model.createData()
        self.rows = [ROWS.index(t) for t in robot.task]
        # Position rows in length-scale units, so rotation and position compare.
        self.scale = np.where(np.array(self.rows) < 3, robot.length_scale, 1.0)[:, None]
        model = robot.model
        # Prismatic joints are compared plainly, revolute ones modulo a turn.
        self.revolute = [
            "P" not in model.joints[model.getJointId(j)].shortname().replace("JointModel", "")
            for j in robot.joints
        ]
        self.rank = 0

    def sv(self, q: np.ndarray) -> np.ndarray:
        J = pin.computeFrameJacobian(
            self.robot.model,
            self.data,
            self.robot.to_pinocchio(q),
            self.robot.frame_id,
            pin.LOCAL_WORLD_ALIGNED,
        )[:, self.robot.idx_v]
        return np.linalg.svd(J[self.rows] / self.scale, compute_uv=False)

    def ratio(self, q: np.ndarray) -> float:
        s = self.sv(q)
        return float(s[self.rank - 1] / max(s[0], 1.0))

    def draws(self, rng: np.random.Generator, k: int, fixed: dict[int, float]) -> np.ndarray:
        Q = self.lo + (self.hi - self.lo) * rng.random((k, self.n))
        for j, v in fixed.items():
            Q[:, j] = v
        return Q

    def estimate_rank(self, rng: np.random.Generator) -> int:
        """The generic rank: the largest numerical rank over random draws."""
        best = 0
        for q in self.draws(rng, RANK_DRAWS, {}):
            s = self.sv(q)
            best = max(best, int(np.sum(s > RANK_TOL * max(s[0], 1.0))))
        self.rank = best
        return best

    def project(self, q0: np.ndarray, moving: list[int]) -> tuple[np.ndarray, float]:
        """Minimise the σ-ratio over the joints ``moving`` from q0 (Powell, bounded)."""
        bounds = [(max(self.lo[j], q0[j] - STEP), min(self.hi[j], q0[j] + STEP)) for j in moving]
        # A start printed as ±π just outside a full-turn limit: start at the limit.
        x0 = np.clip(q0[moving], [b[0] for b in bounds], [b[1] for b in bounds])

        def f(x):
            q = q0.copy()
            q[moving] = x
            return self.ratio(q)

        res = minimize(
            f,
            x0,
            method="Powell",
            bounds=bounds,
            options={"xtol": 1e-10, "ftol": 1e-14, "maxfev": MAXFEV},
        )
        q = q0.copy()
        q[moving] = res.x
        return q, float(res.fun)

    def offset(self, j: int, a: float, b: float) -> float:
        d = a - b
        return abs(math.remainder(d, 2 * math.pi)) if self.revolute[j] else abs(d)


def load(name: str, limb: str, shadowed: bool):
    """The limb as the catalogue loaded it (a one-line spec when a built-in shadows it)."""
    from singscan.model.loading import load_robot

    if not shadowed:
        return load_robot(name, limb=limb)
    # As bench/catalogue.py does: the raw example-robot-data model, not the built-in.
    spec = Path(tempfile.mkdtemp()) / f"{name}.yaml"
    spec.write_text(f"name: {name}\ntype: example-robot-data\nrobot: {name}\n")
    return load_robot(spec, limb=limb)


def mismatch(robot, entry: dict) -> str:
    """Why the loaded limb is not the one the result describes ('' when it is)."""
    res = entry["result"]
    if list(robot.joints) != list(entry["joints"]):
        return f"joints {list(robot.joints)} != {entry['joints']}"
    if list(robot.task) != list(entry["task"]):
        return f"task {list(robot.task)} != {entry['task']}"
    ls = res.get("robot", {}).get("length_scale")
    # The result prints the length scale to 4 decimals.
    if ls is not None and abs(robot.length_scale - ls) > 1e-4 * max(1.0, abs(ls)):
        return f"length scale {robot.length_scale:.6g} != {ls}"
    lim = res.get("settings", {}).get("limits")
    if lim is not None and not np.allclose(np.asarray(robot.limits), np.asarray(lim), atol=1e-9):
        return "limits differ"
    return ""


def examples(f: dict) -> list[np.ndarray]:
    """The family's example configurations, each once."""
    out: list[np.ndarray] = []
    cands = [f.get("example_q")] + list((f.get("examples") or {}).values())
    for q in cands:
        if q is None:
            continue
        q = np.asarray(q, dtype=float)
        if not any(np.array_equal(q, p) for p in out):
            out.append(q)
    return out


def check_limits(limb: Limb, fixed: list[dict]) -> tuple[list[str], list[str]]:
    """(failures, notes) for the published fixed values against the joint limits."""
    fails, notes = [], []
    for x in fixed:
        j, v = x["index"], x["value"]
        lo, hi = limb.lo[j], limb.hi[j]
        out = max(lo - v, v - hi, 0.0)
        if out <= EDGE:
            continue
        full_turn = abs(abs(lo) - math.pi) < PI_TOL and abs(abs(hi) - math.pi) < PI_TOL
        text = f"{x['joint']} = {v:.6g} is {out:.2g} outside [{lo:.6g}, {hi:.6g}]"
        (notes if full_turn else fails).append(text)
    return fails, notes


def depends_only(limb: Limb, exs: list[np.ndarray], names: list[str], rng, k: int) -> str:
    """Whether the surface depends on the joints its label names (``depends_on``) only.

    Not part of the verdict (which asks only that the examples be singular), but it
    is the label's claim: with those joints held at an example's values the others can
    be anything, so redraws of them must stay singular.  A miss is a warning that the
    set is not the product its label describes.
    """
    held = {limb.robot.joints.index(n) for n in names}
    if len(held) >= limb.n:
        return "depends on every joint: no redraw test"
    good, worst = 0, 0.0
    for i in range(k):
        q0 = exs[i % len(exs)]
        q = limb.draws(rng, 1, {j: q0[j] for j in held})[0]
        r = limb.ratio(q)
        good += r < TOL
        worst = max(worst, r)
    text = f"{good}/{k} redraws of the other joints singular (ratio up to {worst:.1e})"
    return text if good == k else f"{WARN}: {text}"


def verify_family(limb: Limb, f: dict, rng: np.random.Generator, k: int) -> tuple[str, str]:
    """(status, text): status is 'pass', 'FAIL' or 'no witness'."""
    fixed = {x["index"]: x["value"] for x in f["fixed"]}
    for x in f["fixed"]:
        if limb.robot.joints[x["index"]] != x["joint"]:
            return "FAIL", f"fixed joint {x['index']} is {limb.robot.joints[x['index']]}"
    cert = f.get("certificate")
    codim = cert["codimension"] if cert else f.get("codimension")
    defining = (cert or f).get("defining_joints") or f.get("depends_on") or []
    fails, notes = check_limits(limb, f["fixed"])
    if cert is None:
        notes.append("no certificate (codimension from the family)")

    exs = examples(f)
    ex_r = [limb.ratio(q) for q in exs]
    ex_bad = [r for r in ex_r if not r < TOL]
    if ex_bad:
        fails.append(
            f"example{'s' if len(exs) > 1 else ''} {len(exs) - len(ex_bad)}/{len(exs)} "
            f"singular (worst ratio {max(ex_bad):.2g})"
        )

    if not fixed:
        if not exs:
            return ("FAIL" if fails else "no witness"), "; ".join(
                fails + notes + ["surface: no example configuration to check"]
            )
        what = f"surface: examples {len(exs)}/{len(exs)} singular (max ratio {max(ex_r):.1e})"
        label = f.get("depends_on") or defining
        text = depends_only(limb, exs, label, rng, k)
        if text.startswith(WARN) and set(defining) != set(label):
            # The certificate names other joints than the label: try those too.
            alt = depends_only(limb, exs, defining, rng, k).removeprefix(WARN + ": ")
            text += f"; holding the certificate's {', '.join(defining)} instead: {alt}"
        notes.append(text)
        if fails:
            return "FAIL", "; ".join(fails + notes)
        return "pass", "; ".join([what] + notes)

    Q = limb.draws(rng, k, fixed)
    if codim is None or len(fixed) >= codim:
        r = np.array([limb.ratio(q) for q in Q])
        good = int(np.sum(r < TOL))
        what = f"slice: {good}/{k} draws singular (max ratio {r.max():.1e})"
        if good < k:
            fails.insert(0, what)
        if fails:
            return "FAIL", "; ".join(fails + notes)
        return "pass", "; ".join([what] + notes)

    moving = sorted(set(fixed) | {limb.robot.joints.index(n) for n in defining})
    landed = held = 0
    worst_hold = 0.0
    for q0 in Q:
        q, r = limb.project(q0, moving)
        if not r < TOL:
            continue
        landed += 1
        off = max(limb.offset(j, q[j], v) for j, v in fixed.items())
        held += off < HOLD
        worst_hold = max(worst_hold, off)
    what = (
        f"surface in slice (moving {len(moving)}): landed {landed}/{k}, "
        f"held {held}/{landed} (worst fixed-value drift {worst_hold:.2g})"
    )
    if landed < MIN_LANDED or held < MIN_HELD_SHARE * landed:
        fails.insert(0, what)
    if fails:
        return "FAIL", "; ".join(fails + notes)
    return "pass", "; ".join([what] + notes)


def limb_class(entry: dict) -> str:
    return f"{len(entry['joints'])} joints, {len(entry['task'])}-D task"


def _counts(c: Counter) -> str:
    return f"pass {c['pass']:3d}  FAIL {c['FAIL']:3d}  no witness {c['no witness']:3d}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--save", type=Path, required=True, help="the DIR of bench/catalogue.py --save DIR"
    )
    ap.add_argument("--robots", nargs="+", default=None)
    # 24: with 12, a further condition that is a curve in two joints is met by too few
    # projections from a 0.6 rad window (the Panda's q5 = -pi/2: 3 of 12, all holding).
    ap.add_argument("--draws", type=int, default=24)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)

    paths = sorted(args.save.glob("*.json"))
    if args.robots:
        want = set(args.robots)
        paths = [p for p in paths if p.stem in want]
        missing = want - {p.stem for p in paths}
        if missing:
            print(f"not in {args.save}: {', '.join(sorted(missing))}", flush=True)
    tally: Counter = Counter()
    by_robot: dict[str, Counter] = defaultdict(Counter)
    by_class: dict[str, Counter] = defaultdict(Counter)
    flagged: list[str] = []
    t_all = time.perf_counter()
    for i, path in enumerate(paths, 1):
        d = json.loads(path.read_text())
        name = d["name"]
        t0 = time.perf_counter()
        print(f"== {name} ({i}/{len(paths)}): {len(d['limbs'])} limb(s)", flush=True)
        if "error" in d:
            print(f"{name} · - · - · skipped (catalogue could not load it: {d['error']})")
            tally["skipped robots"] += 1
        for entry in d["limbs"]:
            limb_name = entry["limb"]
            res = entry.get("result")
            if res is None:
                print(f"{name} · {limb_name} · - · skipped (catalogue error: {entry.get('error')})")
                tally["skipped limbs"] += 1
                continue
            cls = limb_class(entry)
            try:
                robot = load(name, limb_name, bool(d.get("shadowed")))
                why = mismatch(robot, entry)
            except Exception as exc:  # a load failure is a result of this check, not a crash
                robot, why = None, f"load failed: {type(exc).__name__}: {exc}"
            fams = res["families"]
            if why:
                for f in fams or [{"label": "-"}]:
                    line = f"{name} · {limb_name} · {f['label']} · FAIL (limb mismatch: {why})"
                    print(line, flush=True)
                    flagged.append(line)
                    tally["FAIL"] += 1
                    by_robot[name]["FAIL"] += 1
                    by_class[cls]["FAIL"] += 1
                continue
            limb = Limb(robot)
            rank = limb.estimate_rank(np.random.default_rng([args.seed, zlib.crc32(b"rank")]))
            theirs = res.get("summary", {}).get("generic_rank")
            if theirs is not None and theirs != rank:
                print(f"{name} · {limb_name} · note: generic rank {rank} here, {theirs} in result")
            for f in fams:
                key = f"{name}/{limb_name}/{f['label']}".encode()
                rng = np.random.default_rng([args.seed, zlib.crc32(key)])
                status, text = verify_family(limb, f, rng, args.draws)
                line = f"{name} · {limb_name} · {f['label']} · {status} ({text})"
                print(line, flush=True)
                if status != "pass" or WARN in text:
                    flagged.append(line)
                tally["warned"] += WARN in text
                tally[status] += 1
                by_robot[name][status] += 1
                by_class[cls][status] += 1
            if not fams:
                print(f"{name} · {limb_name} · (no families) · nothing to check", flush=True)
        print(f"   {name}: {time.perf_counter() - t0:.1f} s", flush=True)

    checked = tally["pass"] + tally["FAIL"] + tally["no witness"]
    print()
    print(
        f"summary: {len(paths)} robots, {checked} families checked: {tally['pass']} passed, "
        f"{tally['FAIL']} failed, {tally['no witness']} without a witness"
        + (f"; {tally['skipped robots']} robot(s) skipped" if tally["skipped robots"] else "")
        + (f"; {tally['skipped limbs']} limb(s) skipped" if tally["skipped limbs"] else "")
        + (f"; {tally['warned']} passed with a depends-on warning" if tally["warned"] else "")
        + f" ({time.perf_counter() - t_all:.0f} s)"
    )
    print("by limb shape:")
    for cls in sorted(by_class, key=lambda c: (int(c.split()[0]), c)):
        print(f"  {cls:24s} {_counts(by_class[cls])}")
    print("by robot:")
    for name in sorted(by_robot):
        print(f"  {name:28s} {_counts(by_robot[name])}")
    if flagged:
        print("flagged:")
        for line in flagged:
            print("  " + line)
    return 1 if tally["FAIL"] else 0


if __name__ == "__main__":
    sys.exit(main())
