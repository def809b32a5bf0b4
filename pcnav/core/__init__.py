"""The learning core: place cells, actor-critic, path matrix, replay.

Pure numpy/numba; imports no PyBullet, so it can be tested and reused alone.
"""
