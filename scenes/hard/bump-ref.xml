<?xml version="1.0"?>
<!-- Hard case reference for bump-tiny.xml: no bump map. -->
<scene>
  <camera fov="50"><position x="0" y="0" z="0.5"/></camera>
  <light int="20"><position x="1" y="1" z="3"/></light>
  <sphere radius="1">
    <surface specularamount="0.2"/>
    <position x="4" y="0" z="0"/>
  </sphere>
  <plane>
    <surface/>
    <position x="0" y="0" z="-1"/>
  </plane>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
