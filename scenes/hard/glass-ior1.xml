<?xml version="1.0"?>
<!-- Hard case: glass of index 1.0 (equal to the background's) in front of a lit scene,
     path traced. An index-matched interface is no interface: must show the image of
     glass-ior1-without.xml, to within the Monte Carlo noise of both (z-test).
     max_depth is 100 (Russian roulette ends the paths): crossing the glass still counts
     two segments, as in Mitsuba, and with max_depth 6 the light reaching the floor
     through it lost its deepest bounces (z = -6.7 on the floor seen through it). -->
<scene>
  <camera fov="50"/>
  <background><color r="0.2" g="0.2" b="0.25"/></background>
  <sphere radius="0.8" name="glass">
    <surface refractionamount="1" refraction="1.0"/>
    <position x="3" y="0.3" z="0"/>
  </sphere>
  <sphere radius="0.5" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="4" g="4" b="3"/></surface>
    <position x="4" y="-1.5" z="2"/>
  </sphere>
  <sphere radius="0.7"><surface><color r="0.8" g="0.3" b="0.2"/></surface>
    <position x="6" y="0.8" z="-0.3"/></sphere>
  <plane><surface><color r="0.6" g="0.6" b="0.6"/></surface><position x="0" y="0" z="-1"/></plane>
  <render width="32" height="24" integrator="path" spp="128" max_depth="100"/>
</scene>
