"""Shipped policies (weights, model cards, learning curves), inside the package as ``hri_sim.policies``."""
