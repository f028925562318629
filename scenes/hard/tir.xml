<?xml version="1.0"?>
<!-- Hard case: total internal reflection just above and below the critical angle. The
     camera is inside a glass half-space (index 1.5, critical angle 41.81 degrees) and
     looks up at its surface at incidence angles from 31 to 52 degrees under a white
     sky. Must show: F + 2.25 (1 - F) below the critical angle and exactly 1 above it,
     with F the exact Fresnel reflectance (rtref.robustness.analytic.fresnel). -->
<scene>
  <camera fov="30"><position x="0" y="0" z="-1"/><rotate x="0" y="-0.133862" z="0"/></camera>
  <background><color r="1" g="1" b="1"/></background>
  <plane><surface refractionamount="1" refraction="1.5"/></plane>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
