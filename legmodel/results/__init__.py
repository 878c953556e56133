"""Results: the result file of one configuration (``dataset``), a folder of them with its derived
summary (``folder``), the checksums that tell a damaged file (``integrity``) and the file
primitives every writer shares (``store``). The I/O layer: it knows the model and the
transcription's points, never the solver or the search."""

from .dataset import (PipelineResult, elongation, guess_from_dataset, muscles, read_result, result_attrs, spec_of,
                      summary_entry, to_dataset, write_dataset)
from .folder import ResultsFolder
from .integrity import DamagedResult
from .store import atomic, cached_json, git_commit, jsonable, remove_stale_temps, write_json

__all__ = ["DamagedResult", "PipelineResult", "ResultsFolder", "atomic", "cached_json", "elongation", "git_commit",
           "guess_from_dataset", "jsonable", "muscles", "read_result", "remove_stale_temps", "result_attrs", "spec_of",
           "summary_entry", "to_dataset", "write_dataset", "write_json"]
