<?xml version="1.0"?>
<!-- Hard case: coincident and touching CSG faces. Left: A union A (two identical
     spheres); centre: two glass cylinders stacked so that their caps touch at z = 0
     (union); right: B minus B (empty) and C intersected with C. Must show the image of
     csg-coincident-ref.xml: one sphere, one glass cylinder of the double height (no
     internal face, so no Fresnel reflection at z = 0), nothing, one sphere. -->
<scene>
  <camera fov="60"/>
  <light int="30"><position x="-1" y="1" z="3"/></light>
  <background><color r="0.3" g="0.3" b="0.3"/></background>
  <plane><surface><color r="0.5" g="0.5" b="0.5"/></surface><position x="0" y="0" z="-1.2"/></plane>
  <sphere radius="0.6" name="A1"><surface><color r="0.8" g="0.2" b="0.2"/></surface></sphere>
  <sphere radius="0.6" name="A2"><surface><color r="0.8" g="0.2" b="0.2"/></surface></sphere>
  <union left="A1" right="A2"><position x="4" y="1.6" z="0"/></union>
  <cylinder radius="0.5" height="0.8" name="lower"><position x="0" y="0" z="-0.4"/></cylinder>
  <cylinder radius="0.5" height="0.8" name="upper"><position x="0" y="0" z="0.4"/></cylinder>
  <union left="lower" right="upper">
    <surface refractionamount="0.9" refraction="1.5"/>
    <position x="4" y="0" z="0"/><rotate x="0.03" y="0" z="0"/>
  </union>
  <sphere radius="0.5" name="B1"/>
  <sphere radius="0.5" name="B2"/>
  <difference left="B1" right="B2"><position x="4" y="-1.4" z="0.6"/></difference>
  <sphere radius="0.4" name="C1"><surface><color r="0.2" g="0.3" b="0.9"/></surface></sphere>
  <sphere radius="0.4" name="C2"><surface><color r="0.2" g="0.3" b="0.9"/></surface></sphere>
  <intersection left="C1" right="C2"><position x="4" y="-1.4" z="-0.6"/></intersection>
  <render width="48" height="36" integrator="whitted" aa="none"/>
</scene>
