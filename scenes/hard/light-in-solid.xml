<?xml version="1.0"?>
<!-- Hard case: a point light inside an opaque solid sphere standing above a floor.
     Must show: black everywhere (no light escapes the sphere; its outside faces away
     from the light, and every shadow ray from the floor meets the sphere). -->
<scene>
  <camera fov="50"><position x="0" y="0" z="1"/></camera>
  <light int="50"><position x="4" y="0.3" z="0.2"/></light>
  <sphere radius="1"><surface specularamount="0.3"/><position x="4" y="0" z="0"/></sphere>
  <plane><position x="0" y="0" z="-1"/></plane>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
