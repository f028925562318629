<?xml version="1.0"?>
<!-- Hard case: a point light exactly on the floor, at the point that the centre pixel's
     ray hits (33 x 25 pixels, camera straight above), beside a sphere resting on the
     floor. Must show: no NaN or Inf (r = 0 at that pixel), a black floor (the light lies
     in its plane: cos(theta) = 0), the sphere's lit side as the analytic reference. -->
<scene>
  <camera fov="70"><position x="0" y="0" z="3"/><rotate x="0" y="0.25" z="0"/></camera>
  <light int="10"><position x="0" y="0" z="0"/></light>
  <plane><surface><color r="0.7" g="0.7" b="0.7"/></surface></plane>
  <sphere radius="0.5"><surface><color r="0.8" g="0.5" b="0.3"/></surface>
    <position x="0.6" y="0.9" z="0.5"/></sphere>
  <render width="33" height="25" integrator="whitted" aa="none"/>
</scene>
