<?xml version="1.0"?>
<!-- Hard case: a bump height of 10^-6, which perturbs the normal by about 10^-6: must
     show the image of bump-ref.xml (the same scene without the bump map). -->
<scene>
  <camera fov="50"><position x="0" y="0" z="0.5"/></camera>
  <light int="20"><position x="1" y="1" z="3"/></light>
  <sphere radius="1">
    <surface specularamount="0.2"><bumpmap file="textures/ripple.png" height="1e-6"/></surface>
    <position x="4" y="0" z="0"/>
  </sphere>
  <plane>
    <surface><bumpmap file="textures/ripple.png" height="1e-6" scalex="0.5" scaley="0.5"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
