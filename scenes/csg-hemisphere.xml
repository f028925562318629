<?xml version="1.0"?>
<!-- A hemisphere: a sphere minus the half-space below its equator (a plane is the solid
     z <= 0), standing on a floor, seen from slightly above. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="1.5"/>
    <rotate x="0" y="0.05" z="0"/>
  </camera>
  <light int="40"><position x="1" y="2" z="4"/></light>
  <background><color r="0.3" g="0.35" b="0.45"/></background>
  <sphere radius="1" name="ball">
    <surface specularamount="0.3" specularexp="40"><color r="0.8" g="0.6" b="0.2"/></surface>
  </sphere>
  <plane name="cut"/>
  <difference left="ball" right="cut">
    <position x="5" y="0" z="-1"/>
  </difference>
  <plane name="floor">
    <surface><color r="0.5" g="0.5" b="0.5"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
