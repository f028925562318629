<?xml version="1.0"?>
<!-- The Cornell box of scenes/cornell-diffuse.xml with an 8 x 8 texture on the back wall:
     the target of examples/fit_cornell.py (which writes textures/ and varies the values). -->
<scene>
  <camera fov="60">
    <position x="-0.4" y="0" z="0"/>
  </camera>
  <render width="64" height="48" spp="16" max_depth="4" integrator="path"/>
  <plane name="floor"><surface><color r="0.75" g="0.75" b="0.75"/></surface>
    <position x="0" y="0" z="-1.5"/></plane>
  <plane name="ceiling"><surface><color r="0.75" g="0.75" b="0.75"/></surface>
    <position x="0" y="0" z="1.5"/><rotate x="0.5" y="0" z="0"/></plane>
  <plane name="left"><surface><color r="0.75" g="0.15" b="0.12"/></surface>
    <position x="0" y="1.5" z="0"/><rotate x="0.25" y="0" z="0"/></plane>
  <plane name="right"><surface><color r="0.15" g="0.6" b="0.15"/></surface>
    <position x="0" y="-1.5" z="0"/><rotate x="-0.25" y="0" z="0"/></plane>
  <plane name="back"><surface><texture file="textures/target.png" scalex="0.3333333" scaley="0.3333333" offsetx="0.5" offsety="0.5"/></surface>
    <position x="4" y="0" z="0"/><rotate x="0" y="-0.25" z="0"/></plane>
  <plane name="front"><surface><color r="0.75" g="0.75" b="0.75"/></surface>
    <position x="-0.5" y="0" z="0"/><rotate x="0" y="0.25" z="0"/></plane>
  <sphere radius="0.25" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="10" g="9" b="7.5"/></surface>
    <position x="2" y="0" z="1.1"/>
  </sphere>
  <sphere radius="0.55" name="left ball"><surface><color r="0.8" g="0.8" b="0.8"/></surface>
    <position x="2.9" y="0.65" z="-0.95"/></sphere>
  <sphere radius="0.5" name="right ball"><surface><color r="0.7" g="0.7" b="0.3"/></surface>
    <position x="2.0" y="-0.7" z="-1.0"/></sphere>
</scene>
