"""Loads on the beam and their time histories (layer 3: above the beam, below the solvers)."""
