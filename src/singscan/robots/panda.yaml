# Franka Emika Panda (7 DOF, redundant) from example-robot-data, hand frame.
name: panda
type: example-robot-data
robot: panda
frame: panda_hand
