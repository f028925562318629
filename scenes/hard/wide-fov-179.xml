<?xml version="1.0"?>
<!-- Hard case: a 179-degree field of view, from inside a diffuse sphere lit by a point
     light inside it (the camera and the light off the centre). Must show: the analytic
     Lambert value in every pixel, even at the image's edge where the camera rays are
     89.5 degrees off the axis (the image plane is 229 units wide). -->
<scene>
  <camera fov="179"><position x="0.3" y="0.2" z="0.1"/></camera>
  <light int="10"><position x="-0.5" y="0.4" z="0.3"/></light>
  <sphere radius="2">
    <surface><color r="0.5" g="0.5" b="0.5"/></surface>
  </sphere>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
