"""The surface mixture of the scene format: its lobes, Fresnel, textures and bump maps."""
