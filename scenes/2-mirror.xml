<?xml version="1.0"?>
<!-- Report test scene 2 (chapter 13): mirror reflection. A large mirror sphere and, in
     front of it and offset, a small diffuse sphere, which is seen in the large one in a
     spot that gets no direct light. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="0"/>
  </camera>
  <light int="80">
    <position x="1" y="-3" z="5"/>
  </light>
  <background>
    <color r="0.1" g="0.12" b="0.18"/>
  </background>
  <sphere radius="2" name="mirror">
    <surface reflection="0.9"><color r="0.8" g="0.8" b="0.8"/></surface>
    <position x="8" y="0.8" z="0.5"/>
  </sphere>
  <sphere radius="0.6" name="small">
    <surface><color r="0.9" g="0.2" b="0.1"/></surface>
    <position x="4.5" y="-1.4" z="-0.9"/>
  </sphere>
  <plane name="floor">
    <surface><color r="0.6" g="0.6" b="0.6"/></surface>
    <position x="0" y="0" z="-1.5"/>
  </plane>
</scene>
