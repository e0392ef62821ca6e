"""Rollout kernels (private): the packed model, compiled dynamics and RK4, the Pinocchio RK4."""
