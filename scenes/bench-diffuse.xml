<?xml version="1.0"?>
<!-- The benchmark scene (benchmarks/whitted_vs_mitsuba.py, tests/test_mitsuba_agreement.py):
     four matte spheres resting on a matte floor, a warm key light above and to the left
     (+y is the image's left) and a cool fill light to the right, black background. Every
     surface is purely diffuse, so Whitted's integrator and Mitsuba's `direct` integrator
     estimate the same image: direct illumination from the point lights only. -->
<scene>
  <camera fov="50">
    <position x="-1" y="0" z="0.8"/>
    <rotate x="0" y="0.03" z="0"/>
  </camera>
  <render width="256" height="192" integrator="whitted" aa="none"/>
  <light int="30" name="key">
    <color r="1" g="0.95" b="0.85"/>
    <position x="2" y="3" z="4"/>
  </light>
  <light int="12" name="fill">
    <color r="0.8" g="0.9" b="1"/>
    <position x="1" y="-4" z="2"/>
  </light>
  <sphere radius="0.8" name="red">
    <surface><color r="0.8" g="0.25" b="0.2"/></surface>
    <position x="5" y="1.4" z="-0.2"/>
  </sphere>
  <sphere radius="0.7" name="blue">
    <surface><color r="0.2" g="0.45" b="0.8"/></surface>
    <position x="6" y="-0.9" z="-0.3"/>
  </sphere>
  <sphere radius="1" name="green">
    <surface><color r="0.3" g="0.7" b="0.3"/></surface>
    <position x="8.5" y="0.6" z="0"/>
  </sphere>
  <sphere radius="0.4" name="white">
    <surface><color r="0.9" g="0.9" b="0.9"/></surface>
    <position x="3.8" y="-0.1" z="-0.6"/>
  </sphere>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.65"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
