"""The teaching layer: problems small enough to read whole (the pendulum whose spring is co-designed).
"""
