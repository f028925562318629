<?xml version="1.0"?>
<!-- Hard case reference: glass-ior1.xml without the glass sphere. -->
<scene>
  <camera fov="50"/>
  <background><color r="0.2" g="0.2" b="0.25"/></background>
  <sphere radius="0.5" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="4" g="4" b="3"/></surface>
    <position x="4" y="-1.5" z="2"/>
  </sphere>
  <sphere radius="0.7"><surface><color r="0.8" g="0.3" b="0.2"/></surface>
    <position x="6" y="0.8" z="-0.3"/></sphere>
  <plane><surface><color r="0.6" g="0.6" b="0.6"/></surface><position x="0" y="0" z="-1"/></plane>
  <render width="32" height="24" integrator="path" spp="128" max_depth="100"/>
</scene>
