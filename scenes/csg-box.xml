<?xml version="1.0"?>
<!-- A box built from six planes: the intersection of six half-spaces (a plane is the
     solid z <= 0 of its frame), on a floor. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="1.2"/>
    <rotate x="0" y="0.04" z="0"/>
  </camera>
  <light int="40"><position x="1" y="2.5" z="4"/></light>
  <background><color r="0.3" g="0.35" b="0.45"/></background>
  <plane name="bpx">
    <position x="0.5" y="0" z="0"/>
    <rotate x="0" y="0.25" z="0"/>
  </plane>
  <plane name="bnx">
    <position x="-0.5" y="0" z="0"/>
    <rotate x="0" y="-0.25" z="0"/>
  </plane>
  <plane name="bpy">
    <position x="0" y="0.5" z="0"/>
    <rotate x="-0.25" y="0" z="0"/>
  </plane>
  <plane name="bny">
    <position x="0" y="-0.5" z="0"/>
    <rotate x="0.25" y="0" z="0"/>
  </plane>
  <plane name="bpz">
    <position x="0" y="0" z="0.5"/>
    <rotate x="0" y="0" z="0"/>
  </plane>
  <plane name="bnz">
    <position x="0" y="0" z="-0.5"/>
    <rotate x="0.5" y="0" z="0"/>
  </plane>
  <intersection left="bpx" right="bnx" name="bi0">
  </intersection>
  <intersection left="bi0" right="bpy" name="bi1">
  </intersection>
  <intersection left="bi1" right="bny" name="bi2">
  </intersection>
  <intersection left="bi2" right="bpz" name="bi3">
  </intersection>
  <intersection left="bi3" right="bnz" name="box">
    <surface><color r="0.2" g="0.6" b="0.3"/></surface>
    <position x="4" y="0" z="-0.5"/>
    <rotate x="0" y="0" z="0.07"/>
  </intersection>
  <plane name="floor">
    <surface><color r="0.6" g="0.6" b="0.6"/></surface>
    <position x="0" y="0" z="-1.01"/>
  </plane>
</scene>
