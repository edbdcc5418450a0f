"""Report layer: figures (matplotlib object API -> inline SVG), HTML/PDF rendering, JUnit output."""
