"""The diver scenarios (TOML), shipped inside the package as ``hri_sim.scenarios``."""
