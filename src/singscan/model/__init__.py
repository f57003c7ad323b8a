"""Robots: the Robot value, loading (specs, URDF, MJCF, xacro, example-robot-data), builders,
limbs, task choices, generic rank.
"""
