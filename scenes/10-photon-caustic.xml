<?xml version="1.0"?>
<!-- Report test scene 10 (chapter 13): a point light straight above a sphere over a
     floor, and a perfect mirror standing at a right angle to the floor on the right. The
     shadow under the sphere is not black: the mirror reflects the light into it (a
     caustic, L S D E), which a path tracer cannot find from a point light and a photon
     mapper can. In the shadow, the radiance is that of the light's mirror image,
     rho/pi * I cos(theta) / d^2. -->
<scene>
  <camera fov="50">
    <position x="0" y="1.5" z="2"/>
    <rotate x="0" y="0.07" z="-0.04"/>
  </camera>
  <render integrator="photon" photons="300000" k="50" radius="0.25" spp="16"/>
  <light int="20"><position x="5" y="0" z="3"/></light>
  <sphere radius="0.6" name="ball">
    <surface><color r="0.8" g="0.3" b="0.2"/></surface>
    <position x="5" y="0" z="-0.2"/>
  </sphere>
  <plane name="mirror">
    <surface reflection="1"/>
    <position x="0" y="-1.6" z="0"/>
    <rotate x="-0.25" y="0" z="0"/>
  </plane>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.7"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
