"""Numerical tools shared by the solvers (layer 0): continuation, complementarity."""
