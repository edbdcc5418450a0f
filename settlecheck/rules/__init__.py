"""Rules layer: code-limit rule sets (TOML), their evaluation on simulation results, plugins."""
