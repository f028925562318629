<?xml version="1.0"?>
<!-- Hard case reference for csg-coincident.xml: the same solids without coincident
     faces (one sphere, one cylinder of height 1.6, no B, one sphere). -->
<scene>
  <camera fov="60"/>
  <light int="30"><position x="-1" y="1" z="3"/></light>
  <background><color r="0.3" g="0.3" b="0.3"/></background>
  <plane><surface><color r="0.5" g="0.5" b="0.5"/></surface><position x="0" y="0" z="-1.2"/></plane>
  <sphere radius="0.6"><surface><color r="0.8" g="0.2" b="0.2"/></surface>
    <position x="4" y="1.6" z="0"/></sphere>
  <cylinder radius="0.5" height="1.6">
    <surface refractionamount="0.9" refraction="1.5"/>
    <position x="4" y="0" z="0"/><rotate x="0.03" y="0" z="0"/>
  </cylinder>
  <sphere radius="0.4"><surface><color r="0.2" g="0.3" b="0.9"/></surface>
    <position x="4" y="-1.4" z="-0.6"/></sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
