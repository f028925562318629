<?xml version="1.0"?>
<!-- Report test scene 11 (chapter 13): the Cornell box. A different solid colour on
     each wall, two perfect mirror spheres (one bump-mapped), a point light in a
     recess of the ceiling so that only the lower walls and part of the floor are lit
     directly. With global illumination (the path integrator, this file's default) the
     ceiling is lit and
     colours bleed between walls; Whitted leaves the ceiling black. -->
<scene>
  <camera fov="60">
    <position x="-0.4" y="0" z="0"/>
  </camera>
  <render width="256" height="192" spp="256" max_depth="8" integrator="path"/>
  <plane name="floor">
    <surface><color r="0.75" g="0.75" b="0.75"/></surface>
    <position x="0" y="0" z="-1.5"/>
    <rotate x="0" y="0" z="0"/>
  </plane>
  <plane name="left">
    <surface><color r="0.75" g="0.15" b="0.12"/></surface>
    <position x="0" y="1.5" z="0"/>
    <rotate x="0.25" y="0" z="0"/>
  </plane>
  <plane name="right">
    <surface><color r="0.15" g="0.6" b="0.15"/></surface>
    <position x="0" y="-1.5" z="0"/>
    <rotate x="-0.25" y="0" z="0"/>
  </plane>
  <plane name="back">
    <surface><color r="0.2" g="0.3" b="0.7"/></surface>
    <position x="4" y="0" z="0"/>
    <rotate x="0" y="-0.25" z="0"/>
  </plane>
  <plane name="front">
    <surface><color r="0.7" g="0.6" b="0.2"/></surface>
    <position x="-0.5" y="0" z="0"/>
    <rotate x="0" y="0.25" z="0"/>
  </plane>
  <plane name="ceilingslab">
    <position x="0" y="0" z="1.5"/>
    <rotate x="0.5" y="0" z="0"/>
  </plane>
  <plane name="recesspx">
    <position x="2.4" y="0" z="0"/>
    <rotate x="0" y="0.25" z="0"/>
  </plane>
  <plane name="recessnx">
    <position x="1.6" y="0" z="0"/>
    <rotate x="0" y="-0.25" z="0"/>
  </plane>
  <plane name="recesspy">
    <position x="0" y="0.45" z="0"/>
    <rotate x="-0.25" y="0" z="0"/>
  </plane>
  <plane name="recessny">
    <position x="0" y="-0.45" z="0"/>
    <rotate x="0.25" y="0" z="0"/>
  </plane>
  <plane name="recesspz">
    <position x="0" y="0" z="1.9"/>
    <rotate x="0" y="0" z="0"/>
  </plane>
  <plane name="recessnz">
    <position x="0" y="0" z="1.3"/>
    <rotate x="0.5" y="0" z="0"/>
  </plane>
  <intersection left="recesspx" right="recessnx" name="recess0"/>
  <intersection left="recess0" right="recesspy" name="recess1"/>
  <intersection left="recess1" right="recessny" name="recess2"/>
  <intersection left="recess2" right="recesspz" name="recess3"/>
  <intersection left="recess3" right="recessnz" name="recess"/>
  <difference left="ceilingslab" right="recess" name="ceiling">
    <surface><color r="0.75" g="0.75" b="0.75"/></surface>
  </difference>
  <sphere radius="0.55" name="mirror">
    <surface reflection="1"/>
    <position x="2.9" y="0.65" z="-0.95"/>
  </sphere>
  <sphere radius="0.5" name="bumpymirror">
    <surface reflection="1">
      <bumpmap file="textures/bumps.png" height="0.01" scalex="3" scaley="2"/>
    </surface>
    <position x="2.0" y="-0.7" z="-1.0"/>
  </sphere>
  <light int="6"><position x="2" y="0" z="1.75"/></light>
</scene>
