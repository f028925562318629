<?xml version="1.0"?>
<!-- Hard case: the camera inside a glass sphere (index 1.5) under a white sky. Every
     camera ray meets the sphere at normal incidence: F0 = 0.04 reflected, the rest leaves
     and sees the sky, radiance scaled by 1.5^2. Must show: 2.25 (1 - F0)(1 + F0 + F0^2)
     in every pixel (the reflections that Whitted's importance cutoff 1e-3 keeps). -->
<scene>
  <camera fov="90"/>
  <background><color r="1" g="1" b="1"/></background>
  <sphere radius="1"><surface refractionamount="1" refraction="1.5"/></sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
