<?xml version="1.0"?>
<!-- Hard case: a 1 x 1 texture (linear EXR, 0.25 0.5 0.75), repeated with a large scale
     and an offset. Bilinear filtering of one repeated texel is that texel everywhere:
     must show the image of texture-1x1-ref.xml, the same sphere coloured 0.25 0.5 0.75. -->
<scene>
  <camera fov="40"/>
  <light int="20"><position x="0" y="1" z="2"/></light>
  <sphere radius="1">
    <surface><texture file="textures/one-texel.exr" scalex="1000" scaley="0.001" offsetx="0.3" offsety="-7"/></surface>
    <position x="4" y="0" z="0"/>
  </sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
