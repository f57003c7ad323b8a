# Universal Robots UR5 from example-robot-data, tool flange frame, full 6-D task.
name: ur5
type: example-robot-data
robot: ur5
frame: tool0
# The real arm allows two turns on most joints; one turn keeps sweeps and
# families readable (wrist_2_joint = 0 and +/-pi rather than five copies).
limits:
  - [-3.141592653589793, 3.141592653589793]
  - [-3.141592653589793, 3.141592653589793]
  - [-3.141592653589793, 3.141592653589793]
  - [-3.141592653589793, 3.141592653589793]
  - [-3.141592653589793, 3.141592653589793]
  - [-3.141592653589793, 3.141592653589793]
