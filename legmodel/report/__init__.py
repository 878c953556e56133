"""Figures, tables, the animation, the paper's schematics and what every chapter shows first.
"""
