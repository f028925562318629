"""Point lights: radiant intensity ``I * color`` [W/sr], inverse-square falloff.

A surface at distance r whose normal is tilted by theta from the light receives
irradiance ``E = I cos(theta) / r^2`` (scene format, "Frame and units").
"""

from __future__ import annotations

from dataclasses import dataclass

from rtref.backend import Array3f, Color3f, dr


@dataclass
class PointLights:
    position: Array3f
    intensity: Color3f  # I * color, per channel
    count: int

    def at(self, i) -> tuple[Array3f, Color3f]:
        return (dr.gather(Array3f, self.position, i), dr.gather(Color3f, self.intensity, i))
