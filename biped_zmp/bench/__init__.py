"""Benchmarks: how fast the cascade simulates on each path, against a python-control peer."""
