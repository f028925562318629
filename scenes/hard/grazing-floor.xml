<?xml version="1.0"?>
<!-- Hard case: a floor lit and seen at grazing angles: the camera 5 cm above it looking
     7 degrees down, the light 50 units away and 0.5 above (0.6 degrees of elevation).
     Must show: the analytic Lambert falloff everywhere on the floor, no acne (no pixel
     darker than the reference through self-shadowing). -->
<scene>
  <camera fov="60"><position x="0" y="0" z="0.05"/><rotate x="0" y="0.02" z="0"/></camera>
  <light int="1000"><position x="50" y="0" z="0.5"/></light>
  <plane><surface><color r="0.7" g="0.7" b="0.7"/></surface></plane>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
