"""Model layer: assembly of the vertical train-track-bridge model into plain arrays (no time loop)."""
