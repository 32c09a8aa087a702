r"""The layouts the DGM kernel reads and writes, and its constants vector (plain Python).

The compiled kernel (``csrc/dgm.c``) and its numpy twin
(:mod:`smarpod_pin.dgm.rows`) share these: the constants of a robot packed in one
vector ``K`` (:func:`constants`, layout ``K_*``), the per-row output layout ``OUT_*``,
the status codes and the convention codes. The constants vector itself is packed by
:func:`smarpod_pin.dgm.equations.kernel_constants`.
"""

from __future__ import annotations

# -- layout of the constants vector K (float64) --------------------------------------------
K_P0 = 0  #: rotule centres at home (9) [m]
K_AR = 9  #: radial axes (9)
K_AT = 18  #: tangential axes (9)
K_U = 27  #: passive axes (9)
K_D2 = 36  #: squared distances (3) [m^2]
K_INV2D = 39  #: 1 / (2 d) (3) [1/m]
K_UU = 42  #: u_i . u_i (3)
K_UIJ = 45  #: u_i . u_j per pair (3)
K_FLOOR = 48  #: step floor of Newton [m]
K_FH = 49  #: home triangle frame of the platform points (9)
K_CJ = 58  #: centroid of the platform points (3) [m]
K_V = 61  #: platform points in the joint frame (9) [m]
K_PLO = 70  #: passive lower limits minus LIMIT_TOL (3) [m] (the bounds feasibility compares with)
K_PHI = 73  #: passive upper limits plus LIMIT_TOL (3) [m]
K_COS_TILT = 76  #: cos(rotule tilt limit + TILT_TOL)
K_TOP = 77  #: base top height [m]
K_HR = 78  #: home rotation of P (9)
K_E0 = 87  #: E at home (3) [m]
K_JRP = 90  #: rotation of P in the platform joint frame (9)
K_JTP = 99  #: translation of P in the platform joint frame (3) [m]
K_LO = 102  #: actuator lower limits minus LIMIT_TOL (6) [m] (the bounds of the input check)
K_HI = 108  #: actuator upper limits plus LIMIT_TOL (6) [m]
K_JP_ID = 114  #: 1.0 when jMP is the identity
K_HOME_ID = 115  #: 1.0 when the home rotation is the identity
K_LIP = 116  #: Lipschitz constant L of the Newton Jacobian (the uniqueness certificate) [1/m]
K_SIZE = 117

# -- layout of the output vector of track (float64) ----------------------------------------
OUT_JOINTS = 0  #: joint values (9) row-major (3, 3) [m]
OUT_PLATFORM = 9  #: rotation of P (9) row-major then E (3) [m]
OUT_RESIDUAL = 21  #: closure residual [m]
OUT_ITER = 22  #: Newton iterations
OUT_FEASIBLE = 23  #: 1.0 inside every limit
OUT_MODE = 24  #: mode code 0..7
OUT_POSE = 25  #: x, y, z, rx, ry, rz [m, rad]
OUT_POSE_R = 31  #: rotations.matrix of the pose's angles (9) row-major
OUT_ERR = 40  #: max |e| [m] (the error of a failed Newton)
OUT_CERT = 41  #: 1.0 when the root is certified the nearest to the start (:func:`_certified`)
OUT_SIZE = 42

#: Relative margin of the uniqueness certificate (:func:`_certified`): covers the rounding
#: of its constants (about 1e-15 relative) many times over.
CERT_MARGIN = 1e-6
#: Newton steps of the certificate's lower bound of sigma_min(J)^2 (each one a valid bound).
SIGMA_ITER = 6

# -- status codes --------------------------------------------------------------------------
OK = 0
NON_FINITE = 1  #: an actuator value is NaN or infinite
OUT_OF_TRAVEL = 2  #: an actuator value is out of travel
MAX_ITER = 3  #: Newton did not reach tol in max_iter iterations
SINGULAR = 4  #: singular Newton Jacobian
LINE_SEARCH = 5  #: the backtracking found no decrease in 30 halvings

#: Convention codes of :func:`track`.
CONVENTIONS: dict[str, int] = {"thesis": 0, "smaract": 1}
