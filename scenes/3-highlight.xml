<?xml version="1.0"?>
<!-- Report test scene 3 (chapter 13): highlight. One glossy sphere, the light above and
     to the left (+y is the image's left): a bright spot where the light reflects. -->
<scene>
  <camera fov="45">
    <position x="0" y="0" z="0"/>
  </camera>
  <light int="40">
    <position x="2" y="3" z="3"/>
  </light>
  <sphere radius="1.5">
    <surface specularamount="0.5" specularexp="40">
      <color r="1" g="0.5" b="0"/>
    </surface>
    <position x="6" y="0" z="0"/>
  </sphere>
</scene>
