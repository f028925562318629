<?xml version="1.0"?>
<!-- Schlick's BRDF (model="schlick", an extension; the report's SchlickShader with
     colour): three spheres of the same orange colour, roughness 0.02, 0.15 and 0.6 from
     left to right, under a sky and a point light. The colour shows where light arrives
     head-on; rims turn whitish (Schlick's Fresnel). -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="0.5"/>
    <rotate x="0" y="0.02" z="0"/>
  </camera>
  <render integrator="path" spp="128" max_depth="6"/>
  <light int="30"><position x="1" y="2" z="4"/></light>
  <background><color r="0.3" g="0.35" b="0.45"/></background>
  <sphere radius="0.7">
    <surface model="schlick" roughness="0.02"><color r="0.9" g="0.45" b="0.1"/></surface>
    <position x="5" y="1.6" z="-0.3"/>
  </sphere>
  <sphere radius="0.7">
    <surface model="schlick" roughness="0.15"><color r="0.9" g="0.45" b="0.1"/></surface>
    <position x="5" y="0" z="-0.3"/>
  </sphere>
  <sphere radius="0.7">
    <surface model="schlick" roughness="0.6"><color r="0.9" g="0.45" b="0.1"/></surface>
    <position x="5" y="-1.6" z="-0.3"/>
  </sphere>
  <plane name="floor">
    <surface><color r="0.6" g="0.6" b="0.6"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
