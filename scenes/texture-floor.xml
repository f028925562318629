<?xml version="1.0"?>
<!-- A chequered infinite floor, scaled (one board per 4 units) and offset by a quarter
     of a board, with a textured cylinder (side and caps) standing on it. -->
<scene>
  <camera fov="50">
    <position x="0" y="0" z="1.5"/>
    <rotate x="0" y="0.06" z="0"/>
  </camera>
  <light int="60"><position x="2" y="2" z="5"/></light>
  <background><color r="0.35" g="0.45" b="0.6"/></background>
  <plane name="floor">
    <surface><texture file="textures/checker.png" scalex="0.25" scaley="0.25" offsetx="0.25" offsety="0.25"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
  <cylinder radius="0.6" height="1.6" name="can">
    <surface specularamount="0.2" specularexp="30">
      <texture file="textures/checker.png" scalex="2" scaley="1"/>
    </surface>
    <position x="5" y="0.5" z="-0.2"/>
    <rotate x="0" y="0" z="0.1"/>
  </cylinder>
</scene>
