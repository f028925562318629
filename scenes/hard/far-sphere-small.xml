<?xml version="1.0"?>
<!-- Hard case: far-sphere.xml scaled by 10^-3 (lengths x 10^-3, intensity x 10^-6, so
     that irradiance I/r^2 is unchanged). Must show: the same image as far-sphere.xml. -->
<scene>
  <camera fov="0.01"/>
  <light int="0.0001"><position x="9.995" y="0.003" z="0.004"/></light>
  <sphere radius="0.001">
    <surface><color r="0.8" g="0.6" b="0.4"/></surface>
    <position x="10" y="0" z="0"/>
  </sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
