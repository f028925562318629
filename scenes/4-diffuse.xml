<?xml version="1.0"?>
<!-- Report test scene 4 (chapter 13): diffuse. Scene 3 with a matte sphere, the light above and
     to the left (+y is the image's left): brighter where the normal faces the light. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="0"/>
  </camera>
  <light int="40">
    <position x="2" y="3" z="3"/>
  </light>
  <sphere radius="1.5">
    <surface specularamount="0">
      <color r="1" g="0.5" b="0"/>
    </surface>
    <position x="6" y="0" z="0"/>
  </sphere>
</scene>
