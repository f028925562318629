<?xml version="1.0"?>
<!-- A textured die: the CSG die whose faces carry a chequerboard (each face shows
     the planes' own UVs, 2 x 2 checks per unit), pips dark. -->
<scene>
  <camera fov="40">
    <position x="0" y="0" z="1.3"/>
    <rotate x="0" y="0.045" z="0"/>
  </camera>
  <light int="30"><position x="0.5" y="2" z="4"/></light>
  <light int="6"><position x="0" y="-2" z="1"/></light>
  <background><color r="0.25" g="0.3" b="0.4"/></background>
  <plane name="dpx">
    <position x="0.5" y="0" z="0"/>
    <rotate x="0" y="0.25" z="0"/>
  </plane>
  <plane name="dnx">
    <position x="-0.5" y="0" z="0"/>
    <rotate x="0" y="-0.25" z="0"/>
  </plane>
  <plane name="dpy">
    <position x="0" y="0.5" z="0"/>
    <rotate x="-0.25" y="0" z="0"/>
  </plane>
  <plane name="dny">
    <position x="0" y="-0.5" z="0"/>
    <rotate x="0.25" y="0" z="0"/>
  </plane>
  <plane name="dpz">
    <position x="0" y="0" z="0.5"/>
    <rotate x="0" y="0" z="0"/>
  </plane>
  <plane name="dnz">
    <position x="0" y="0" z="-0.5"/>
    <rotate x="0.5" y="0" z="0"/>
  </plane>
  <intersection left="dpx" right="dnx" name="di0">
  </intersection>
  <intersection left="di0" right="dpy" name="di1">
  </intersection>
  <intersection left="di1" right="dny" name="di2">
  </intersection>
  <intersection left="di2" right="dpz" name="di3">
  </intersection>
  <intersection left="di3" right="dnz" name="cube">
    <position x="0" y="0" z="0"/>
    <rotate x="0" y="0" z="0"/>
  </intersection>
  <sphere radius="0.12" name="pip_top">
    <surface><color r="0.05" g="0.05" b="0.05"/></surface>
    <position x="0" y="0" z="0.5"/>
  </sphere>
  <sphere radius="0.12" name="pip_f1">
    <surface><color r="0.05" g="0.05" b="0.05"/></surface>
    <position x="-0.5" y="0.2" z="0.2"/>
  </sphere>
  <sphere radius="0.12" name="pip_f2">
    <surface><color r="0.05" g="0.05" b="0.05"/></surface>
    <position x="-0.5" y="-0.2" z="-0.2"/>
  </sphere>
  <sphere radius="0.12" name="pip_s1">
    <surface><color r="0.05" g="0.05" b="0.05"/></surface>
    <position x="-0.25" y="0.5" z="0.25"/>
  </sphere>
  <sphere radius="0.12" name="pip_s2">
    <surface><color r="0.05" g="0.05" b="0.05"/></surface>
    <position x="0" y="0.5" z="0"/>
  </sphere>
  <sphere radius="0.12" name="pip_s3">
    <surface><color r="0.05" g="0.05" b="0.05"/></surface>
    <position x="0.25" y="0.5" z="-0.25"/>
  </sphere>
  <union left="pip_top" right="pip_f1" name="pips0"/>
  <union left="pips0" right="pip_f2" name="pips1"/>
  <union left="pips1" right="pip_s1" name="pips2"/>
  <union left="pips2" right="pip_s2" name="pips3"/>
  <union left="pips3" right="pip_s3" name="pips4"/>
  <difference left="cube" right="pips4" name="die">
    <surface specularamount="0.15" specularexp="40"><texture file="textures/checker.png" scalex="0.5" scaley="0.5"/></surface>
    <position x="4" y="0" z="-0.5"/>
    <rotate x="0" y="0" z="0.07"/>
  </difference>
  <plane name="floor">
    <surface><color r="0.6" g="0.6" b="0.6"/></surface>
    <position x="0" y="0" z="-1.01"/>
  </plane>
</scene>
