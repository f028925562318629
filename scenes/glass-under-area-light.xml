<?xml version="1.0"?>
<!-- A glass sphere on a floor under an area light (an emitting sphere above it): a
     caustic focused below the sphere, soft shadows. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="1"/>
    <rotate x="0" y="0.05" z="0"/>
  </camera>
  <render spp="256" max_depth="10"/>
  <background><color r="0.03" g="0.03" b="0.04"/></background>
  <sphere radius="0.3" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="20" g="18" b="15"/></surface>
    <position x="4.5" y="0.8" z="2.5"/>
  </sphere>
  <sphere radius="0.8" name="glass">
    <surface refractionamount="1" refraction="1.5"/>
    <position x="4.5" y="0" z="-0.2"/>
  </sphere>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.7"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
