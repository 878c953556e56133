"""The book's studies: each computes from the reproduction's results or its run specifications,
caches its answer as JSON beside them, and says its cost.
"""
