"""Point lights: radiant intensity ``I * color`` [W/sr], inverse-square falloff.

A surface at distance r whose normal is tilted by theta from the light receives
irradiance ``E = I cos(theta) / r^2`` (scene format, "Frame and units").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtref.core.backend import Array3f, Color3f, UInt32, dr


@dataclass
class PointLights:
    position: Array3f
    intensity: Color3f  # I * color, per channel
    count: int
    _rows: list = field(default_factory=list)

    def __post_init__(self):
        # One broadcast scalar per light, for the unrolled loop over lights (gathered,
        # so gradients reach the arrays; evaluated once).
        self._rows = [(dr.gather(Array3f, self.position, UInt32(i)),
                       dr.gather(Color3f, self.intensity, UInt32(i)))
                      for i in range(self.count)]
        dr.eval(self._rows)

    def at(self, i: int) -> tuple[Array3f, Color3f]:
        return self._rows[i]
