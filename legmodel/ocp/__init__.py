"""The optimal control problem: collocation schemes, variable layout, starts, the cost and
constraints at one point, the transcriptions, the NLP with compiled derivatives, one stage's
problem, mesh continuation, nesting of configurations, verification, IPOPT's profiles.
"""
