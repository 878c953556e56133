"""One thread per solve, set before casadi loads IPOPT's linear algebra.

With two OpenMP threads MUMPS gained no wall time on this problem but spent 80 % of its CPU time
in the kernel (measured: 10.7 of 13.4 s on 100 iterations), which starves the other solve when
two run side by side. Set OMP_NUM_THREADS or OPENBLAS_NUM_THREADS yourself to override.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
