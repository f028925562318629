<?xml version="1.0"?>
<!-- The path tracer's benchmark scene (benchmarks/path_vs_mitsuba.py,
     tests/test_path_mitsuba.py): four matte spheres and a glass sphere on a matte floor,
     lit by an emitting sphere above them (an area light, out of the frame), a cool point
     light to the right (+y is the image's left) and a dim blue-grey environment. The
     camera looks down enough that the horizon is out of the frame. Every surface is pure
     diffuse, pure glass or an emitter, the subset benchmarks/mitsuba_dict.py translates
     to Mitsuba 3 exactly. -->
<scene>
  <camera fov="50">
    <position x="-1" y="0" z="1.5"/>
    <rotate x="0" y="0.06" z="0"/>
  </camera>
  <render width="256" height="192" spp="64" integrator="path" max_depth="8"/>
  <background><color r="0.05" g="0.06" b="0.08"/></background>
  <light int="6" name="fill">
    <color r="0.8" g="0.9" b="1"/>
    <position x="2" y="-3" z="3"/>
  </light>
  <sphere radius="0.35" name="lamp">
    <surface><color r="0" g="0" b="0"/><emission r="15" g="13" b="10"/></surface>
    <position x="5.5" y="0" z="2"/>
  </sphere>
  <sphere radius="0.6" name="glass">
    <surface refractionamount="1" refraction="1.5"/>
    <position x="4.8" y="0.3" z="-0.4"/>
  </sphere>
  <sphere radius="0.7" name="red">
    <surface><color r="0.8" g="0.25" b="0.2"/></surface>
    <position x="5.3" y="1.8" z="-0.3"/>
  </sphere>
  <sphere radius="0.6" name="blue">
    <surface><color r="0.2" g="0.45" b="0.8"/></surface>
    <position x="6.5" y="-1.4" z="-0.4"/>
  </sphere>
  <sphere radius="0.9" name="green">
    <surface><color r="0.3" g="0.7" b="0.3"/></surface>
    <position x="8" y="0.8" z="-0.1"/>
  </sphere>
  <sphere radius="0.4" name="white">
    <surface><color r="0.9" g="0.9" b="0.9"/></surface>
    <position x="4" y="-0.5" z="-0.6"/>
  </sphere>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.65"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
