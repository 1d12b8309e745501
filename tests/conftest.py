"""Settings shared by every test process (the main one and each pytest-xdist worker).

One BLAS thread per process. The suite runs two workers on this 2-core machine; OpenBLAS's own
threads on top of them compete for the same cores and spin while they wait: a 150 x 150
``scipy.linalg.eig`` took 3 s instead of 0.01 s, and the dense buckling comparisons with it. The
variables must be set before numpy is first imported, which is why they live here (pytest loads
this file before any test module); a value the caller exported wins.
"""

from __future__ import annotations

import os

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

for _variable in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_variable, "1")
