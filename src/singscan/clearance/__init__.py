"""Distance to the nearest singularity: certified radii, the nearest search, MoveIt Servo
thresholds, many poses.
"""
