"""The global search over basins: the starts (``starts``), the jobs (``jobs``), which coarse optima
go on (``ranking``), the multi-configuration driver (``driver``: the coarse starts and the
seeds; ``refinement``; ``repair``: the nesting certificate's repair), one configuration on its own
(``single``), results embedded in other configurations (``embedding``), the basins found (``basins``),
the ``search`` command: its engine (``deep``), its archive's units (``archive``) and index
(``index``), and ``reproduce`` from
an archive (``rebuild``).
"""

from .basins import FINDINGS, ROBUST, basin_summary, findings, rebuilt, seeds_table, starts_table, unstarred
from .ranking import (MIDDLE_ITER, REFINE_APART, REFINE_MAX, REFINE_WITHIN, Coarse, best_candidate, candidates,
                         motion_apart, start_records)
from .driver import (INFEASIBLE, Units, coarse_step, planned_jobs, reproduce, reproduce_groups, search_once,
                     seed_step, specs_for)
from .groups import SOURCE_ATTR, Group, Slot, cached
from .jobs import (Carried, Carrying, FixedJob, Job, JobContext, MiddleJob, RefineJob, RepairJob, SeedJob, StartJob,
                   fixed_job, middle_job, refine_job, repair_job, rigid_job, search_map, seed_job, start_job)
from .refinement import carry, middle_step, refine_chosen, refine_round, refine_step
from .repair import REPAIR_ROUNDS, repair_step
from .single import run_pipeline
from .starts import (DESIGN_RANGE, PAPER_START, RETIME_RANGE, START_FACTORS, StartKind, StartPlan, fit_time, gamma_of,
                     start_plan, starting_designs)
from .embedding import embed_result, embed_solution
from .archive import DamagedUnit, UnitStore, archive_key, read_unit, search_key, unit_key, write_unit
from .index import archive_index, candidate_files, kendall_tau
from .ahead import Ahead
from .rebuild import ARCHIVES, Match, archive_folders, covers, find, rebuild_step, shipped
from .deep import DEFAULT_STARTS, deep_search, distinct_optima, level_step, ranking_level

__all__ = [
    # starts
    "START_FACTORS", "RETIME_RANGE", "DESIGN_RANGE", "PAPER_START", "StartKind", "StartPlan", "starting_designs",
    "start_plan", "gamma_of", "fit_time",
    # candidates
    "REFINE_WITHIN", "REFINE_MAX", "REFINE_APART", "MIDDLE_ITER", "Coarse", "candidates", "motion_apart",
    "best_candidate", "start_records",
    # jobs
    "JobContext", "Job", "FixedJob", "StartJob", "SeedJob", "MiddleJob", "RefineJob", "RepairJob", "rigid_job",
    "fixed_job", "start_job", "seed_job", "middle_job", "refine_job", "repair_job", "search_map", "Carried", "Carrying",
    # one configuration; results moved between configurations
    "run_pipeline", "embed_solution", "embed_result",
    # the multi-configuration driver
    "Group", "Slot", "cached", "specs_for", "planned_jobs", "reproduce", "reproduce_groups", "search_once",
    "coarse_step", "seed_step", "middle_step", "refine_step", "refine_round", "repair_step", "REPAIR_ROUNDS",
    "INFEASIBLE", "refine_chosen", "Units", "carry",
    # the search command and its archive
    "DEFAULT_STARTS", "deep_search", "ranking_level", "distinct_optima", "level_step", "UnitStore", "DamagedUnit",
    "write_unit", "read_unit", "search_key", "unit_key", "kendall_tau", "archive_index", "candidate_files",
    "archive_key",
    # reproduce from an archive
    "ARCHIVES", "SOURCE_ATTR", "Match", "Ahead", "shipped", "archive_folders", "covers", "find", "rebuild_step",
    # the basins found
    "starts_table", "basin_summary", "FINDINGS", "findings", "ROBUST", "rebuilt", "seeds_table", "unstarred",
]
