"""Analysis layer: cases, simulation driver, indices, sweep, superposition, threshold, execution."""
