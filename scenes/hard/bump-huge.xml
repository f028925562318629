<?xml version="1.0"?>
<!-- Hard case: an extreme bump height (10^6) on a sphere and a plane. The shading normal
     then lies almost in the tangent plane. Must show: no NaN or Inf (the normal stays a
     unit vector), float32 equal to float64 within the stated tolerance away from the
     texture's creases. -->
<scene>
  <camera fov="50"><position x="0" y="0" z="0.5"/></camera>
  <light int="20"><position x="1" y="1" z="3"/></light>
  <sphere radius="1">
    <surface specularamount="0.2"><bumpmap file="textures/ripple.png" height="1e6"/></surface>
    <position x="4" y="0" z="0"/>
  </sphere>
  <plane>
    <surface><bumpmap file="textures/ripple.png" height="1e6" scalex="0.5" scaley="0.5"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
