"""Aspects and cuspidality: the singularity-free regions of joint space and IK branches.

An **aspect** is a connected component of the regular configurations
``{q in the joint domain : rank J(q) = r_g}`` (full-turn revolute joints are
circles, other joints intervals).  :func:`find_aspects` counts them from
random samples joined by *certified* walks (every segment covered by certified
singularity-free balls, :mod:`.joins`), so two samples in one component are
proven to share an aspect; samples with different *proven labels* (the sign of
det J and the side of each joint hyperplane on which det J vanishes,
:mod:`.factors`) are proven to lie in different aspects, which gives a lower
bound.  The count is ``certain`` when the components of the regular samples
equal that lower bound at the last two stages of the search: then every sample
lies in an aspect counted exactly once, and only an aspect too small for any
sample to land in it (a share below about 1/samples) could be missing.

An arm is **cuspidal** when one aspect holds two IK solutions of one pose
(:mod:`.branches`).
"""

# Re-exported with ``as`` (no ``__all__``), so that the API reference documents each
# name once, in its home module.
from singscan.aspects.result import Aspect as Aspect
from singscan.aspects.result import AspectsResult as AspectsResult
from singscan.aspects.result import Branches as Branches
from singscan.aspects.result import Evidence as Evidence
from singscan.aspects.result import Witness as Witness
from singscan.aspects.scan import find_aspects as find_aspects
from singscan.aspects.settings import AspectSettings as AspectSettings
