"""Excitation layer: what every wheel rolls over (settlement-induced rail deformation, random
irregularity, deterministic defects). Pure numpy/scipy, vectorised."""
