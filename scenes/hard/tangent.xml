<?xml version="1.0"?>
<!-- Hard case: rays tangent to a sphere and to a cylinder. The light lies in the plane
     of the camera's silhouettes, so shadow rays graze the terminators as camera rays
     graze the silhouettes. Must show: no NaN or Inf, the analytic Lambert image, float32
     equal to float64 except where a pixel centre's ray is tangent within rounding. -->
<scene>
  <camera fov="40"/>
  <light int="40"><position x="5" y="-6" z="0"/></light>
  <sphere radius="1"><position x="5" y="-0.6" z="0"/></sphere>
  <cylinder radius="0.5" height="2"><position x="5" y="1.2" z="0"/></cylinder>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
