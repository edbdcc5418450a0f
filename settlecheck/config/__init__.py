"""Configuration layer: project file schema, component library (no physics, no numerics)."""
