"""Ground helpers with no robotics in them: the angle wrap, medians, strict JSON, the on-disk
cache, interrupts, progress, output files, units, the Hessian stencil, the old module paths."""
