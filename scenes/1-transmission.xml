<?xml version="1.0"?>
<!-- Report test scene 1 (chapter 13): transmission. A partly transparent sphere in front
     of a wall, the light behind the camera: the wall and the floor are seen through the
     sphere, bent, and the floor's horizon appears lower through it. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="0"/>
  </camera>
  <light int="60">
    <position x="-2" y="1.5" z="3"/>
  </light>
  <background refraction="1">
    <color r="0.05" g="0.05" b="0.08"/>
  </background>
  <sphere radius="1" name="lens">
    <surface refractionamount="0.9" refraction="1.5" specularamount="0">
      <color r="0.9" g="0.9" b="1"/>
    </surface>
    <position x="4" y="0" z="0"/>
  </sphere>
  <plane name="wall">
    <surface><color r="0.8" g="0.7" b="0.3"/></surface>
    <rotate x="0" y="-0.25" z="0"/>
    <position x="9" y="0" z="0"/>
  </plane>
  <plane name="floor">
    <surface><color r="0.3" g="0.5" b="0.8"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
