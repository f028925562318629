<?xml version="1.0"?>
<!-- Hard case: far-sphere.xml scaled by 10^3 (lengths x 10^3, intensity x 10^6).
     Must show: the same image as far-sphere.xml. -->
<scene>
  <camera fov="0.01"/>
  <light int="100000000"><position x="9995000" y="3000" z="4000"/></light>
  <sphere radius="1000">
    <surface><color r="0.8" g="0.6" b="0.4"/></surface>
    <position x="10000000" y="0" z="0"/>
  </sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
