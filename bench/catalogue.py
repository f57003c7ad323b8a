"""The singularity catalogue of example-robot-data: every robot, every limb.

    nice python bench/catalogue.py [--samples N] [--seed S] [--out docs/catalogue.md]
                                   [--robots NAME ...] [--save DIR] [--no-aspects]

Sweeps each limb of each robot that ``singscan robots`` lists under
example-robot-data (the limbs :mod:`singscan.model.limbs` finds, each with its
default task) with the same seed and sample count, and writes a Markdown page:
per robot and limb, the joints, the generic rank, the singular families (the
equation of each, or the joints a surface depends on, and its class) and the
time taken; robots that cannot be loaded here are listed with the one-line
reason singscan gives.  Each 6-joint arm (full 6-D task, frame not a foot, sole or
ankle) also gets its aspects (``find_aspects`` with its default settings, what
``singscan aspects ROBOT --limb LIMB --json`` runs): the count and whether it is
certain.  Prints one line per limb and the total time, which the page records too.

CPU heavy: about 25 minutes of sweeps on one core for the 167 limbs, plus up to a
minute per 6-joint arm for the aspects (19 arms: about 15 more minutes); the page
gives the total, the sum of every robot's own time.  Run it with ``nice``, one
worker per process.  ``--save DIR`` keeps each robot's result in ``DIR/NAME.json``
and reuses it on the next run, so a cut-off run resumes, and two processes given
disjoint ``--robots`` can share the work before a last run writes the page from DIR;
a kept result without aspects (``--no-aspects``) gets them on a run without that flag,
so the sweeps can all be done first.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "catalogue.md"


def _version(package: str) -> str:
    try:
        return version(package)
    except PackageNotFoundError:
        return "not installed"


def _commit() -> str:
    import subprocess

    try:
        out = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return out.stdout.strip()


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _source(name: str) -> str | Path:
    """What to load: the name, or a one-line spec when a built-in spec would shadow it."""
    from singscan.model.loading import builtin_specs

    if name not in builtin_specs():
        return name
    # A built-in spec of the same name would win; the catalogue is of the raw model.
    spec = Path(tempfile.mkdtemp()) / f"{name}.yaml"
    spec.write_text(f"name: {name}\ntype: example-robot-data\nrobot: {name}\n")
    return spec


def add_notes(robot: dict) -> None:
    """Each limb's one-line notes, as ``singscan sweep`` prints them (planar task, a
    frame on the last joint's axis, swept from the branch point); cheap, so results
    kept by an older run get them on the next."""
    from singscan.model.choices import robot_notes
    from singscan.model.loading import load_limbs

    if "error" in robot or all("notes" in e for e in robot["limbs"]):
        return
    notes = {r.frame: robot_notes(r) for r in load_limbs(_source(robot["name"]))}
    for e in robot["limbs"]:
        e["notes"] = notes.get(e["limb"], [])


def sweep_robot(
    name: str,
    samples: int,
    seed: int,
    method: str | None = None,
    max_joints: int | None = None,
    points: bool = False,
    aspects: bool = False,
) -> dict:
    """Load and sweep every limb of one robot; a load failure is a reason, not a crash.

    ``method`` None is singscan's default (scrambled Sobol'), which the rerun line uses;
    ``max_joints``: only the limbs of at most that many joints; ``points``: keep each
    family's refined points (``entry["points"]``, one list per family, for
    ``bench/family_coverage.py``); ``aspects``: each 6-joint arm's aspect count and whether
    it is certain (``entry["aspects"]``).
    """
    from singscan.classify.analysis import Settings
    from singscan.engines.driver import run_sweep
    from singscan.exceptions import SingscanError
    from singscan.model.choices import robot_notes
    from singscan.model.loading import load_limbs
    from singscan.sampling.plan import make_plan

    source = _source(name)
    t0 = time.perf_counter()
    try:
        robots = load_limbs(source)
    except SingscanError as exc:
        return {"name": name, "error": str(exc), "load_s": time.perf_counter() - t0, "limbs": []}
    except Exception as exc:  # a bug: keep the other robots, say so on the page
        reason = f"unexpected {type(exc).__name__}: {exc}"
        return {"name": name, "error": reason, "bug": True, "load_s": 0.0, "limbs": []}
    load_s = time.perf_counter() - t0
    limbs = []
    for r in robots:
        if max_joints is not None and r.n > max_joints:
            continue
        t1 = time.perf_counter()
        entry: dict = {
            "limb": r.frame,
            "joints": list(r.joints),
            "task": list(r.task),
            "notes": robot_notes(r),
        }
        try:
            plan = make_plan(r.limits, method, samples, None, seed)
            res = run_sweep(r, plan, Settings())
            entry["result"] = res.to_json()
            if points:
                entry["points"] = [[m.q.tolist() for m in f.members] for f in res.families]
        except SingscanError as exc:
            entry["error"] = str(exc)
        except Exception as exc:  # a bug: keep the other limbs, say so on the page
            entry["error"] = f"unexpected {type(exc).__name__}: {exc}"
            entry["bug"] = True
        entry["time_s"] = time.perf_counter() - t1
        if aspects and is_arm6(r) and "error" not in entry:
            entry["aspects"] = _aspects(r)
        limbs.append(entry)
    return {
        "name": name,
        "load_s": load_s,
        "limbs": limbs,
        "seed": seed,
        "shadowed": source != name,
    }


LEG_TOKENS = frozenset({"foot", "sole", "ankle"})


def is_arm6(robot) -> bool:
    """A 6-joint arm: 6 moving joints, the full 6-D task, an end frame not a foot."""
    return _arm6(robot.n, robot.task, robot.frame)


def _arm6(n: int, task, frame: str) -> bool:
    from singscan.model.limbs import name_tokens

    return n == 6 and len(task) == 6 and not LEG_TOKENS & set(name_tokens(frame))


def _entry_aspects(e: dict) -> dict | None:
    """A limb entry's aspects; for a 6-joint arm a run left without them, a reason."""
    if "aspects" in e:
        return e["aspects"]
    if "error" not in e and _arm6(len(e["joints"]), e["task"], e["limb"]):
        return {"error": "the run was cut for time", "time_s": 0.0}
    return None


def _aspects(robot) -> dict:
    """The aspects of one arm with the defaults of ``singscan aspects``: count, certain."""
    from singscan.aspects import find_aspects
    from singscan.exceptions import SingscanError

    t0 = time.perf_counter()
    try:
        res = find_aspects(robot)
    except SingscanError as exc:
        return {"error": str(exc), "time_s": time.perf_counter() - t0}
    except Exception as exc:  # a bug: keep the catalogue, say so on the page
        return {"error": f"unexpected {type(exc).__name__}: {exc}", "time_s": 0.0}
    return {
        "count": res.count,
        "certain": res.certain,
        "lower_bound": res.evidence.lower_bound,
        "time_s": time.perf_counter() - t0,
    }


def fill_aspects(robot: dict) -> bool:
    """Count the aspects of the 6-joint arms of a kept result that has none (a run
    with ``--no-aspects`` first, the aspects after); whether any was added."""
    from singscan.model.loading import load_limbs

    todo = [e for e in robot.get("limbs", []) if "aspects" not in e and "error" not in e]
    if "error" in robot or not todo:
        return False
    arms = {r.frame: r for r in load_limbs(_source(robot["name"])) if is_arm6(r)}
    added = False
    for e in todo:
        if e["limb"] in arms:
            e["aspects"] = _aspects(arms[e["limb"]])
            print(
                f"{robot['name']} · {e['limb']}: aspects {_aspects_text(e['aspects'])}", flush=True
            )
            added = True
    return added


def _aspects_text(a: dict) -> str:
    if "error" in a:
        return f"not counted: {a['error']}"
    if a["certain"]:
        return f"{a['count']} (certain)"
    # Not settled: components the walks did not join, or labels not all told apart.
    lb = f"; proven lower bound {a['lower_bound']}" if "lower_bound" in a else ""
    return f"{a['count']} (not settled{lb})"


def _limb_section(robot: dict, e: dict, samples: int) -> list[str]:
    lines = [f"### {robot['name']} · {e['limb']}", ""]
    n = len(e["joints"])
    lines.append(f"- joints ({n}): {', '.join(f'`{j}`' for j in e['joints'])}")
    lines.append(f"- task: {' '.join(e['task'])}")
    for note in (
        MODEL_NOTES.get(robot["name"]),
        LIMB_NOTES.get((robot["name"], e["limb"])),
        *e.get("notes", []),
    ):
        if note:
            lines.append(f"- note: {note}")
    # The command that reproduces this section (the default method, the catalogue's seed).
    # A built-in spec of the same name shadows the raw model: a one-line spec then.
    target = f"{robot['name']}.yaml" if robot.get("shadowed") else robot["name"]
    lines.append(
        f"- rerun: `singscan sweep {target} --limb {e['limb']} "
        f"--samples {samples} --seed {robot.get('seed', 0)}`"
        + (
            f" with `{robot['name']}.yaml` holding `type: example-robot-data` and "
            f"`robot: {robot['name']}`"
            if robot.get("shadowed")
            else ""
        )
    )
    if "error" in e:
        lines += [f"- **not swept**: {e['error']}", ""]
        return lines
    res = e["result"]
    sm = res["summary"]
    lines.append(f"- generic rank: {sm['generic_rank']}")
    lines.append(
        f"- samples: {sm['samples']:,} (Sobol), singular {sm['singular']:,}, "
        f"in band {sm['in_band']:,}; time {e['time_s']:.2f} s"
    )
    a = _entry_aspects(e)
    if a is not None:
        lines.append(
            f"- aspects: {_aspects_text(a)}; `singscan aspects {target} --limb {e['limb']} "
            f"--json`" + (f", {a['time_s']:.1f} s" if "count" in a else "")
        )
    fams = res["families"]
    if not fams:
        blind = any("lies on the axis" in n for n in e.get("notes", []))
        lines += [
            "",
            f"No singular family found in {samples:,} samples: "
            + (
                "the frame does not see its last joint (see the note), so the rank is "
                "the same everywhere."
                if blind
                else "either there is none in this task, or the singular set has "
                "codimension 2 or more (as in redundant arms) and samples rarely meet it."
            ),
            "",
        ]
        return lines
    lines += [
        "",
        "| family | class | dimension (codim) | certificate | hits | band fraction |",
        "|---|---|---|---|---:|---:|",
    ]
    for f in fams:
        kind = f["classification"]
        if f["mixed"]:
            kind += " (mixed: " + ", ".join(f"{k} {v}" for k, v in f["kinds"].items()) + ")"
        c = f.get("certificate")
        dim = f"{c['dimension']} ({c['codimension']})" if c else "–"
        lines.append(
            f"| {_cell(f['label'])} | {_cell(kind)} | {dim} | {_cell(_certificate(c))} | "
            f"{_hits(f)} | {f['band_fraction']:.2%} |"
        )
    lines.append("")
    return lines


def _hits(f: dict) -> str:
    """Independent hits (distinct samples refined onto the family), marked when few."""
    cov = f["coverage"]
    return f"{cov['hits']:,}" + (" (few: a sweep this size may miss it)" if cov["few"] else "")


#: What a row must say about the model example-robot-data gives under that name.
MODEL_NOTES = {
    # ur3_gripper and ur3_limited load UR3 files (ur3_gripper.urdf,
    # ur3_joint_limited_robot.urdf); only ur3 loads ur5_robot.urdf.
    "ur3": "example-robot-data 5.0.0 maps `ur3` to the UR5 model (ur5_robot.urdf: the UR5's "
    "link lengths and limits): this row is the UR5's",
}


def _talos_elbow(side: str) -> str:
    return (
        f"the arm's elbow set is arm_{side}_4_joint = -0.1487 (the elbow angle where the "
        "shoulder-to-wrist distance is largest, the elbow axis being 0.02 m off the "
        f"shoulder and wrist axes) and one more condition (arm_{side}_1_joint's axis misses "
        "the shoulder point by 0.137 m, so joint 1 moves the wrist centre along the "
        "shoulder-wrist line unless its velocity there is perpendicular to it): "
        "codimension 2. Checked with plain Pinocchio + SVD "
        "(tests/singular_set/test_coverage.py): bounded minimisation of the sigma ratio "
        "from random starts reaches below 1e-8, always at that elbow angle; at that angle "
        "with the other joints random the median sigma ratio is 6e-4. This sweep meets it: "
        f"the boundary members of 'surface depending on arm_{side}_4_joint' lie at "
        "arm_4 = -0.1487 (its interior member lies off that angle, on another set); the "
        "certificate reads codimension 1 there (singscan's normal-space rank sees one "
        "direction, the independent check two)"
    )


_SHORT_TURN = (
    "every joint's range is ±3.14159265, 7.2e-9 rad short of a full turn: singscan takes "
    "the joints as intervals, not circles, so the aspects are counted in a box cut at ±π "
    "(the model without a gripper, ±2π, has circles)"
)
for _name in ("ur3_gripper", "ur5_gripper"):
    MODEL_NOTES[_name] = (MODEL_NOTES[_name] + "; " if _name in MODEL_NOTES else "") + _SHORT_TURN

#: What a row must say about one limb beyond its families.
LIMB_NOTES = {
    ("talos", "gripper_left_base_link"): _talos_elbow("left"),
    ("talos", "gripper_right_base_link"): _talos_elbow("right"),
}


def _certificate(c: dict | None) -> str:
    """A family's certificate in a few words: each claimed value and how it held."""
    if not c:
        return "–"
    if not c["claims"]:
        return f"no fixed value claimed; merged {c['merged']}" if c["merged"] > 1 else "–"
    parts = []
    for k in c["claims"]:
        verdict = "held" if k["published"] else "dropped"
        parts.append(f"{k['joint']} {verdict} {k['held']}/{k['landed']} of {c['draws']} draws")
    return "; ".join(parts) + (f"; {c['merged']} fragments merged" if c["merged"] > 1 else "")


def robot_time(r: dict) -> float:
    """One robot's own time: loading, its sweeps and its aspect counts (s)."""
    limbs = r.get("limbs", [])
    return (
        r.get("load_s", 0.0)
        + sum(e["time_s"] for e in limbs)
        + sum(e["aspects"]["time_s"] for e in limbs if "aspects" in e)
    )


def write_page(results: list[dict], samples: int, seed: int, total_s: float, out: Path) -> None:
    import singscan

    ok = [r for r in results if "error" not in r]
    failed = [r for r in results if "error" in r]
    n_limbs = sum(len(r["limbs"]) for r in ok)
    lines = [
        "# Singularity catalogue: example-robot-data",
        "",
        "Where are my arm's singularities? For every robot that `singscan robots` lists "
        "under example-robot-data, each limb (the chain from the root, or from the "
        "floating base held fixed, to one end effector; see `singscan info ROBOT`) swept "
        f"with {samples:,} Sobol samples, seed {seed}, in its default task (full 6-D; "
        "position for point contacts, frames named foot, contact or tip, on fewer than "
        "6 joints). Built-in specs do not shadow the raw models here (`ur5`, `panda`). "
        "Families are the singular sets "
        "found: an equation when joints sit at fixed values, else the joints a surface "
        "depends on; **boundary** singularities lie on the edge of the reachable set, "
        "**interior** ones inside it. Every family carries its certificate: each fixed "
        "value it was grouped by, checked on 16 draws of the other joints (held = the "
        "draws landing on the singular set that landed on that value; a value not "
        "holding is dropped, and the family then reads 'q = c and a surface in ...'), "
        "and the set's dimension (codimension: the rank of its normal space). Arms "
        "sharing a torso with another limb are swept from the branch point, the torso "
        "held. Hits: the distinct samples whose refinement landed on the family; below 5, "
        "marked few (a sweep of this size misses such a set about e^-hits of the time: "
        "`bench/family_coverage.py` compares with a 10x larger sweep). Each limb's rerun line "
        "reproduces its section (the default method, scrambled Sobol', for every joint count). "
        "Aspects (6-joint arms): the singularity-free regions of joint space within the "
        "limits, as `singscan aspects` counts them with its defaults (4,000 samples, seed 0); "
        "certain when the count is settled (the components found equal the proven lower "
        "bound at the last stages), else not settled: the true count may differ.",
        "",
        f"Generated by `bench/catalogue.py` on {datetime.now(timezone.utc):%Y-%m-%d} with "
        f"singscan {singscan.__version__} (commit {_commit()}), Pinocchio {_version('pin')}, "
        f"example-robot-data {_version('example-robot-data')}, Python "
        f"{platform.python_version()}: {len(ok)} robots, {n_limbs} limbs swept, "
        f"{len(failed)} robots not loadable here; total {total_s:.0f} s, the sum of the "
        "robots' own wall times (one worker each; machine load makes them longer).",
        "",
        "| robot | limbs (joints) | families | aspects (6-joint arms) | time (s) |",
        "|---|---|---:|---|---:|",
    ]
    for r in results:
        if "error" in r:
            lines.append(f"| {r['name']} | not loadable: {_cell(r['error'])} | – | – | – |")
            continue
        limbs = ", ".join(f"{e['limb']} ({len(e['joints'])})" for e in r["limbs"])
        fams = sum(len(e.get("result", {}).get("families", [])) for e in r["limbs"])
        asp = "; ".join(
            f"{e['limb']}: {_aspects_text(a)}"
            for e in r["limbs"]
            if (a := _entry_aspects(e)) is not None
        )
        lines.append(
            f"| [{r['name']}](#{r['name']}) | {_cell(limbs)} | {fams} | {_cell(asp or '–')} | "
            f"{robot_time(r):.1f} |"
        )
    lines.append("")
    for r in ok:
        lines += [f"## {r['name']}", ""]
        lines.append(f"Loaded in {r['load_s']:.2f} s; {len(r['limbs'])} limb(s).")
        lines.append("")
        for e in r["limbs"]:
            lines += _limb_section(r, e, samples)
    if failed:
        lines += ["## Not loadable here", ""]
        lines += [f"- **{r['name']}**: {r['error']}" for r in failed]
        lines.append("")
    out.write_text("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2048, help="Sobol samples per limb")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--robots", nargs="*", help="only these example-robot-data names")
    ap.add_argument("--save", type=Path, help="keep/reuse each robot's result in DIR/NAME.json")
    ap.add_argument("--no-aspects", action="store_true", help="skip the aspect counts")
    ap.add_argument("--no-page", action="store_true", help="only fill --save, write no page")
    args = ap.parse_args()
    from singscan.model.loading import _example_robot_data_names

    names = args.robots or _example_robot_data_names()
    t0 = time.perf_counter()
    results = []
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
    for name in names:
        kept = args.save / f"{name}.json" if args.save else None
        if kept is not None and kept.exists():
            r = json.loads(kept.read_text())
            if r.get("samples") == args.samples and r.get("seed") in (None, args.seed):
                if not args.no_aspects and fill_aspects(r):
                    kept.write_text(json.dumps(r))
                results.append(r)
                continue
        r = sweep_robot(name, args.samples, args.seed, aspects=not args.no_aspects)
        r["samples"] = args.samples
        if kept is not None:
            kept.write_text(json.dumps(r))
        results.append(r)
        if "error" in r:
            print(f"{name}: not loadable: {r['error']}", flush=True)
        for e in r["limbs"]:
            fams = len(e.get("result", {}).get("families", []))
            status = e.get("error") or f"{fams} families"
            if "aspects" in e:
                status += f", aspects {_aspects_text(e['aspects'])}"
            print(
                f"{name} · {e['limb']}: {len(e['joints'])} joints, {status}, {e['time_s']:.2f} s",
                flush=True,
            )
    for r in results:
        add_notes(r)
    # The sum of every robot's own time: the same whether resumed or run in parts.
    total = sum(robot_time(r) for r in results)
    if args.no_page:
        print(f"{len(names)} robots in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_page(results, args.samples, args.seed, total, args.out)
    print(f"{len(names)} robots, {total:.1f} s of robot time; wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
