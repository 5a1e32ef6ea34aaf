"""gmsh builders of the sponge geometries."""
