"""Simulation: the cascade diagram, its C++ and batched fast paths, sensor chain, monitors."""
