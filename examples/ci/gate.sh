#!/usr/bin/env bash
# Gate a robot trajectory in CI: fail when its path crosses a singularity, or
# comes closer to one than a margin, anywhere between the waypoints too.
#
#   examples/ci/gate.sh ROBOT TRAJECTORY [MARGIN]
#
# MARGIN bounds sigma_min/sigma_max (= 1/condition number) along the whole
# path; default 0.01, i.e. condition number at most 100.  Prints one summary
# line.  Exit 0: clear; 1: singular or below the margin; 2: bad input (the
# reason is on stderr).  Needs `singscan` and `python3` on PATH (no jq);
# set SINGSCAN to run another singscan command.
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: $0 ROBOT TRAJECTORY [MARGIN]" >&2
  exit 2
fi
robot=$1
trajectory=$2
margin=${3:-0.01}
singscan=${SINGSCAN:-singscan}

# Reads the singscan.path/2 JSON (see `singscan schema path`) on stdin.
summary='
import json, sys

text = sys.stdin.read()
if not text.strip():
    sys.exit(0)  # singscan refused the input and said why; the pipeline keeps its exit code
r = json.loads(text)
margin = float(sys.argv[1])
kinds = {}
for e in r["events"]:
    kinds[e["kind"]] = kinds.get(e["kind"], 0) + 1
w = r["worst"]
if w["waypoint"] is not None:
    at = "waypoint %d" % w["waypoint"]
else:
    at = "segment %d t=%.4f" % (w["segment"], w["t"])
ok = "singular" not in r["flags"] and r["min_ratio"] >= margin
print("%s %s %s: %d waypoints; events: %s; worst sigma_min/sigma_max %.3g at %s (%s); "
      "ill-conditioned over %.1f%% of the path; margin %g"
      % ("PASS" if ok else "FAIL", r["robot"]["name"], r["trajectory"]["source"],
         r["trajectory"]["waypoints"],
         ", ".join("%d %s" % (n, k) for k, n in kinds.items()) or "none",
         r["min_ratio"], at, w["classification"], 100 * r["ill_conditioned_fraction"], margin))
sys.exit(0 if ok else 1)
'

# --margin also makes singscan validate it and report near-singular events below it.
"$singscan" path "$robot" "$trajectory" --margin "$margin" --json \
  | python3 -c "$summary" "$margin"
