import os

# one BLAS/OpenMP thread inside solves unless OCP_SOLVER_THREADS says otherwise: set before
# numpy loads (threadpoolctl, when installed, also limits them around each solve)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, os.environ.get("OCP_SOLVER_THREADS", "1"))

from ocp.cli import main  # noqa: E402

raise SystemExit(main())
