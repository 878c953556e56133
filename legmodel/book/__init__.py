"""The book's build: offline assets, cached solves, papermill execution, Jupyter Book.
"""
