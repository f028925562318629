<?xml version="1.0"?>
<!-- The white furnace: a lossless diffuse sphere (C = 1) inside a uniform white
     environment. Every pixel must render 1 (within noise); anything else is a bug in
     energy conservation. -->
<scene>
  <camera fov="45"/>
  <render integrator="path" spp="64" max_depth="64"/>
  <background><color r="1" g="1" b="1"/></background>
  <sphere radius="1">
    <surface><color r="1" g="1" b="1"/></surface>
    <position x="3" y="0" z="0"/>
  </sphere>
</scene>
