"""Monolithic reference models of the cosim scenarios, used to validate co-simulation results."""
