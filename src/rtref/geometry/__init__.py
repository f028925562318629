"""Rays, the three primitive solids and closest-hit queries over a whole wavefront."""
