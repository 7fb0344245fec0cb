"""Analyses of linear and linearized models: modes, frequency response, Fourier road input."""
