"""Solving one configuration: the stages of Fig. 5, the refinement and its release, mesh continuation.
"""
