<?xml version="1.0"?>
<!-- Report test scene 6 (chapter 13): CSG intersection. The same two spheres
     intersected: a lens, red on the left, blue on the right (each side of the lens is
     the surface of the sphere centred on the other side). -->
<scene>
  <camera fov="45"/>
  <light int="30"><position x="-1" y="1" z="2"/></light>
  <background><color r="0.05" g="0.05" b="0.05"/></background>
  <sphere radius="1" name="A">
    <surface specularamount="0.2" specularexp="30"><color r="0.9" g="0.15" b="0.1"/></surface>
    <position x="0" y="-0.5" z="0"/>
  </sphere>
  <sphere radius="1" name="B">
    <surface specularamount="0.2" specularexp="30"><color r="0.15" g="0.25" b="0.9"/></surface>
    <position x="0" y="0.5" z="0"/>
  </sphere>
  <intersection left="A" right="B">
    <position x="3.5" y="0" z="0"/>
    <rotate x="0" y="0" z="0.01"/>
  </intersection>
</scene>
