<?xml version="1.0"?>
<!-- A glass lens (the intersection of two spheres) in front of a chequered floor: the
     checks are seen through it, magnified and bent. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="1"/>
    <rotate x="0" y="0.04" z="0"/>
  </camera>
  <light int="50"><position x="0" y="2" z="4"/></light>
  <background><color r="0.4" g="0.45" b="0.55"/></background>
  <sphere radius="2" name="A"><position x="0" y="1.6" z="0"/></sphere>
  <sphere radius="2" name="B"><position x="0" y="-1.6" z="0"/></sphere>
  <intersection left="A" right="B" name="lens">
    <surface refractionamount="0.95" refraction="1.5"><color r="1" g="1" b="1"/></surface>
    <position x="4" y="0" z="0.2"/>
    <rotate x="0" y="0" z="0.25"/>
  </intersection>
  <plane name="floor">
    <surface><texture file="textures/checker.png" scalex="0.25" scaley="0.25"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
