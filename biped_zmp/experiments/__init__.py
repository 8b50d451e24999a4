"""Experiments: scenarios, runs and claims, metrics, faults and Monte Carlo campaigns."""
