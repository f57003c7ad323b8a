"""The default value of each tunable parameter that the CLI shows in its --help.

A ground module without numpy: the library's signatures and the CLI's option
declarations both read the values from here, so ``singscan --help`` shows them
without importing what computes with them.
"""

#: Relative rank tolerance: σ_i counts when σ_i > tol · max(σ_1, RANK_FLOOR).
DEFAULT_TOL = 1e-6
#: Condition number above which a configuration is ill-conditioned for pseudoinverse IK.
DEFAULT_KAPPA = 100.0
#: Euler convention of the gimbal-lock check.
DEFAULT_EULER = "ZYX"
#: |det T| below this is gimbal lock: |cos β| < 1e-2 is within 0.57° of ±90° for ZYX.
DEFAULT_GIMBAL_TOL = 1e-2
#: σ_min/σ_max below this marks a sample for refinement onto the singular set.
DEFAULT_BAND = 1e-2

#: Grid points per joint of the joint-plane map: a 2R map (40 401 samples)
#: sweeps and renders in a few seconds, and its cells are about 3 px wide.
DEFAULT_MAP_GRID = 201
#: Sobol samples of a workspace map over more than two joints.
DEFAULT_MAP_SAMPLES = 20_000
#: Pixels per inch of a map.
DEFAULT_DPI = 100
#: Figure size (px at DEFAULT_DPI) of one map panel.
PANEL_SIZE = (700, 580)

#: Largest joint move between two checked points of a path (rad, or m for prismatic joints).
DEFAULT_STEP = 0.01
#: σ_min/σ_max below this is near-singular on a path when no --margin is given (κ > 1000).
NEAR_SINGULAR = 1e-3
