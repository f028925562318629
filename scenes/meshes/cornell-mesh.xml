<?xml version="1.0"?>
<!-- A Cornell box made of meshes (written by scenes/make_meshes.py): PLY quads for the
     walls, an OBJ box with split UVs, a smooth sphere mesh, an emitting quad. -->
<scene>
  <camera fov="60">
    <position x="-0.4" y="0" z="0"/>
  </camera>
  <render width="256" height="192" spp="256" max_depth="8" integrator="path"/>
  <mesh file="floor.ply" name="floor">
    <surface><color r="0.75" g="0.75" b="0.75"/></surface>
  </mesh>
  <mesh file="ceiling.ply" name="ceiling">
    <surface><color r="0.75" g="0.75" b="0.75"/></surface>
  </mesh>
  <mesh file="left.ply" name="left">
    <surface><color r="0.75" g="0.15" b="0.12"/></surface>
  </mesh>
  <mesh file="right.ply" name="right">
    <surface><color r="0.15" g="0.6" b="0.15"/></surface>
  </mesh>
  <mesh file="back.ply" name="back">
    <surface><color r="0.2" g="0.3" b="0.7"/></surface>
  </mesh>
  <mesh file="front.ply" name="front">
    <surface><color r="0.7" g="0.6" b="0.2"/></surface>
  </mesh>
  <mesh file="box.obj" scale="0.8" smooth="false" name="box">
    <surface><color r="0.75" g="0.75" b="0.75"/></surface>
    <position x="2.9" y="0.6" z="-1.1"/>
    <rotate x="0" y="0" z="0.06"/>
  </mesh>
  <mesh file="sphere-small.ply" scale="0.5" name="ball">
    <surface><color r="0.6" g="0.55" b="0.3"/></surface>
    <position x="2.0" y="-0.7" z="-1.0"/>
  </mesh>
  <mesh file="light.ply" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="12" g="11" b="9"/></surface>
  </mesh>
</scene>
