<?xml version="1.0"?>
<!-- Hard case reference for texture-1x1.xml: the colour instead of the texture. -->
<scene>
  <camera fov="40"/>
  <light int="20"><position x="0" y="1" z="2"/></light>
  <sphere radius="1">
    <surface><color r="0.25" g="0.5" b="0.75"/></surface>
    <position x="4" y="0" z="0"/>
  </sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
