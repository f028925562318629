<?xml version="1.0"?>
<!-- Report test scene 8 (chapter 13): a chequerboard image on a sphere (8 x 4 checks
     around and pole to pole, with scalex 1 and scaley 0.5 of an 8 x 8 board). -->
<scene>
  <camera fov="45"/>
  <light int="40"><position x="0" y="2" z="3"/></light>
  <background><color r="0.2" g="0.2" b="0.25"/></background>
  <sphere radius="1.5">
    <surface specularamount="0.1" specularexp="30">
      <texture file="textures/checker.png" scalex="1" scaley="0.5"/>
    </surface>
    <position x="5" y="0" z="0"/>
    <rotate x="0.05" y="0" z="0.1"/>
  </sphere>
</scene>
