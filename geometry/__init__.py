"""gmsh builders for sponge geometries (sponge body, atrium, osculum, bath, muscle fibres)."""
