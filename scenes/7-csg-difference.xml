<?xml version="1.0"?>
<!-- Report test scene 7 (chapter 13): CSG difference. The blue sphere cut out of the
     red one; the camera moved along y so that the hole is seen, and it is blue (the
     cutter's surface lines it, facing into the cutter). -->
<scene>
  <camera fov="45">
    <position x="1.2" y="-2.8" z="0.5"/>
    <rotate x="0" y="0.022" z="0.125"/>
  </camera>
  <light int="25"><position x="1" y="-2.8" z="1.2"/></light>
  <background><color r="0.05" g="0.05" b="0.05"/></background>
  <sphere radius="1" name="A">
    <surface specularamount="0.2" specularexp="30"><color r="0.9" g="0.15" b="0.1"/></surface>
    <position x="0" y="0.25" z="0"/>
  </sphere>
  <sphere radius="1" name="B">
    <surface specularamount="0.2" specularexp="30"><color r="0.15" g="0.25" b="0.9"/></surface>
    <position x="0" y="-0.25" z="0"/>
  </sphere>
  <difference left="A" right="B">
    <position x="4" y="0" z="0"/>
    <rotate x="0.03" y="0" z="0.02"/>
  </difference>
</scene>
