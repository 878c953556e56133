"""Runtime: one parallel map over this process, local processes or a Dask cluster, the process
pools it uses, and progress lines. Knows nothing of the leg: every layer above may use it.
"""

from .parallel import default_jobs, executor, in_process, on_cluster, run_map, weight_of
from .pool import process_pool
from .progress import Account, account, clock, phase, phase_over, stamped, ticker

__all__ = ["run_map", "weight_of", "executor", "default_jobs", "in_process", "on_cluster", "process_pool",
           "Account", "account", "clock", "phase", "phase_over", "stamped", "ticker"]
