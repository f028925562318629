<?xml version="1.0"?>
<!-- Hard case: a solid standing on the floor (a cylinder whose bottom cap lies in the
     floor's plane) lit by a light 2 cm above the floor beside it, seen from above. Must
     show: the analytic shadow, with no light leaking under the cylinder's edge into it,
     and the Lambert values elsewhere. -->
<scene>
  <camera fov="90"><position x="0" y="0" z="6"/><rotate x="0" y="0.25" z="0"/></camera>
  <light int="5"><position x="2" y="0" z="0.02"/></light>
  <plane><surface><color r="0.7" g="0.7" b="0.7"/></surface></plane>
  <cylinder radius="1" height="0.5">
    <surface><color r="0.3" g="0.6" b="0.3"/></surface>
    <position x="0" y="0" z="0.25"/>
  </cylinder>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
