<?xml version="1.0"?>
<!-- An emitting closed mesh (written by scenes/make_meshes.py) above a floor, beside a
     diffuse sphere: an area light whose shape is a triangle mesh. -->
<scene>
  <camera fov="45">
    <position x="-1" y="0" z="0.6"/>
    <rotate x="0" y="0.03" z="0"/>
  </camera>
  <render width="160" height="120" spp="256" max_depth="6" integrator="path"/>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.7"/></surface>
  </plane>
  <sphere radius="0.5" name="ball">
    <surface><color r="0.6" g="0.3" b="0.2"/></surface>
    <position x="3" y="0.6" z="0.5"/>
  </sphere>
  <mesh file="glow.ply" scale="0.35" name="glow">
    <surface><color r="0" g="0" b="0"/><emission r="6" g="6" b="5"/></surface>
    <position x="3" y="-0.6" z="0.9"/>
  </mesh>
</scene>
