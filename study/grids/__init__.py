"""Perturbation grids (issue 5): initial conditions, joint torques, body parameters and
boundary conditions, run as vectorized batches on the model library's integrators.

This package's ``__init__`` imports nothing, so that spawned FMU-check workers
(``study.grids.fmu_check``) start without the host having imported ``arm3``.
"""
