"""Photon mapping: the photon kd-tree, photon tracing and the radiance estimates."""
