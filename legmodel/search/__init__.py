"""The global search over basins: starts, jobs, candidates, the multi-configuration driver
(seeds and the nesting certificate's repair) and the basins found.
"""
