<?xml version="1.0"?>
<!-- rtref's default scene (the README's Quick start): a diffuse, a glossy, a mirror and
     a glass sphere on a floor, two point lights and a blue-grey sky. -->
<scene>
  <camera fov="50">
    <position x="-1" y="0" z="0.6"/>
    <rotate x="0" y="0.02" z="0"/>
  </camera>
  <render width="256" height="192" spp="16" integrator="auto" aa="stochastic"/>
  <light int="30" name="key">
    <color r="1" g="0.95" b="0.85"/>
    <position x="1" y="3" z="4"/>
  </light>
  <light int="8" name="fill">
    <color r="0.8" g="0.9" b="1"/>
    <position x="0" y="-4" z="2"/>
  </light>
  <background refraction="1">
    <color r="0.35" g="0.45" b="0.6"/>
  </background>
  <sphere radius="0.8" name="matte">
    <surface><color r="0.8" g="0.25" b="0.2"/></surface>
    <position x="5" y="1.4" z="-0.2"/>
  </sphere>
  <sphere radius="0.8" name="glossy">
    <surface specularamount="0.3" specularexp="60"><color r="0.2" g="0.5" b="0.8"/></surface>
    <position x="6" y="-0.6" z="-0.2"/>
  </sphere>
  <sphere radius="1" name="mirror">
    <surface reflection="0.85"><color r="0.9" g="0.9" b="0.9"/></surface>
    <position x="8" y="0.8" z="0"/>
  </sphere>
  <sphere radius="0.55" name="glass">
    <surface refractionamount="0.95" refraction="1.5"><color r="1" g="1" b="1"/></surface>
    <position x="3.6" y="-0.9" z="-0.45"/>
  </sphere>
  <cylinder radius="0.3" height="1.2" name="pillar">
    <surface specularamount="0.2" specularexp="20"><color r="0.9" g="0.8" b="0.3"/></surface>
    <position x="4.5" y="-2.3" z="-0.4"/>
  </cylinder>
  <plane name="floor">
    <surface><color r="0.7" g="0.7" b="0.65"/></surface>
    <position x="0" y="0" z="-1"/>
  </plane>
</scene>
