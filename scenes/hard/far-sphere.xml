<?xml version="1.0"?>
<!-- Hard case: a unit sphere 10^4 units from the camera, filling the view through a
     0.01-degree field of view (also the narrow-fov case). Must show: the Lambert shading
     of the analytic reference (rtref.robustness.analytic.lambert) and float32 equal to
     float64 within 512 ULP x 10^4 (the distance-to-radius ratio) of the peak radiance. -->
<scene>
  <camera fov="0.01"/>
  <light int="100"><position x="9995" y="3" z="4"/></light>
  <sphere radius="1">
    <surface><color r="0.8" g="0.6" b="0.4"/></surface>
    <position x="10000" y="0" z="0"/>
  </sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
