"""Integrators: each estimates the radiance arriving along a wavefront of camera rays."""
