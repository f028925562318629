"""The surface mixture of the scene format: its lobes, Fresnel and (later) textures."""
