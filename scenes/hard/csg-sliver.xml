<?xml version="1.0"?>
<!-- Hard case: thin CSG slivers. Left: a lens 2e-3 thick, the intersection of two unit
     spheres 1.998 apart, seen edge-on-ish; right: a shell 1e-3 thick (a sphere minus a
     concentric one 0.999 in radius) cut open by a plane. Must show: no NaN or Inf, the
     shell's inside (its inner surface, lit through the opening), float32 equal to float64
     within 512 ULP x 10^3 (radius over thickness) except at the slivers' edges. -->
<scene>
  <camera fov="50"/>
  <light int="40"><position x="0" y="1" z="4"/></light>
  <sphere radius="1" name="L1"><position x="0" y="-0.999" z="0"/></sphere>
  <sphere radius="1" name="L2"><position x="0" y="0.999" z="0"/></sphere>
  <intersection left="L1" right="L2">
    <surface><color r="0.9" g="0.7" b="0.2"/></surface>
    <position x="5" y="1.3" z="0"/><rotate x="0" y="0" z="0.08"/>
  </intersection>
  <sphere radius="1" name="outer"/>
  <sphere radius="0.999" name="inner"/>
  <difference left="outer" right="inner" name="shell"/>
  <plane name="cut"><rotate x="0" y="0.125" z="0"/></plane>
  <intersection left="shell" right="cut">
    <surface><color r="0.3" g="0.7" b="0.9"/></surface>
    <position x="5" y="-1.2" z="0"/><rotate x="0" y="0" z="0.4"/>
  </intersection>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
