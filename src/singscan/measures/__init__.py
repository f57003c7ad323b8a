"""Measures of a task Jacobian: singular-value metrics and Euler-angle gimbal lock."""
