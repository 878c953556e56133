"""Runtime: one parallel map over this process, local processes or a Dask cluster, the process
pools it uses (whose processes end with the run), how a run stops on a signal, and progress
lines. Knows nothing of the leg: every layer above may use it.
"""

from .lifeline import die_with_parent, owned_by_run, start_server, worker_started
from .parallel import (
    CONNECT_TIMEOUT,
    SchedulerUnreachable,
    default_jobs,
    executor,
    in_process,
    on_cluster,
    run_map,
    weight_of,
)
from .pool import kill_workers, process_pool
from .progress import Account, account, clock, phase, phase_over, stamped, ticker
from .stopping import EXIT_STATUS, stopping

__all__ = ["run_map", "weight_of", "executor", "default_jobs", "in_process", "on_cluster", "SchedulerUnreachable",
           "CONNECT_TIMEOUT", "process_pool", "kill_workers", "die_with_parent", "owned_by_run", "worker_started",
           "start_server", "stopping", "EXIT_STATUS", "Account", "account", "clock", "phase", "phase_over", "stamped",
           "ticker"]
