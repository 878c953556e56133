"""Runtime: one parallel map over this process, local processes or a Dask cluster, the process
pools it uses, and progress lines. Knows nothing of the leg: every layer above may use it.
"""
