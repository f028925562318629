<?xml version="1.0"?>
<!-- Report test scene 9 (chapter 13): a sphere with a random height map looks bumpy
     (the height field repeats 4 x 2 times over the sphere). -->
<scene>
  <camera fov="45"/>
  <light int="40"><position x="0" y="2" z="3"/></light>
  <background><color r="0.2" g="0.2" b="0.25"/></background>
  <sphere radius="1.5">
    <surface specularamount="0.3" specularexp="40">
      <color r="0.8" g="0.5" b="0.3"/>
      <bumpmap file="textures/bumps.png" height="0.04" scalex="4" scaley="2"/>
    </surface>
    <position x="5" y="0" z="0"/>
  </sphere>
</scene>
