# Gate robot trajectories on singularities in GitHub Actions.
#
# Copy to .github/workflows/singularity-gate.yml in your repository and point
# ROBOT / TRAJECTORY at your robot (a built-in name, a spec, a URDF) and your
# trajectory file (CSV, JSON or YAML of joint values).  The job fails when the
# path (waypoints and the straight segments between them) is singular or its
# sigma_min/sigma_max drops below MARGIN anywhere.
name: singularity gate

on:
  push:
  pull_request:

env:
  ROBOT: ur5
  TRAJECTORY: examples/ci/ur5_clear.csv
  MARGIN: "0.01"

jobs:
  gate:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"

      - name: Install singscan
        # Inside the singscan repository itself, use `pip install .` instead.
        run: pip install singscan

      - name: Check the trajectory (tables in the log)
        run: singscan path "$ROBOT" "$TRAJECTORY" --fail-on singular --margin "$MARGIN"

      - name: Gate with a one-line summary
        run: examples/ci/gate.sh "$ROBOT" "$TRAJECTORY" "$MARGIN"

      - name: Save the JSON report
        if: always()
        run: singscan path "$ROBOT" "$TRAJECTORY" --json > singscan-path.json

      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: singscan-path
          path: singscan-path.json
