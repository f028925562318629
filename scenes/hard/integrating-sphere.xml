<?xml version="1.0"?>
<!-- Hard case (Monte Carlo): the path tracer inside a closed diffuse sphere (albedo 0.5,
     radius 2) with a point light off the centre, through a 179-degree field of view.
     In a sphere every point sees the same share of every other, so the light scattered
     more than once is uniform: L = rho/pi E_direct(p) + rho^2 Phi / (pi A (1 - rho)),
     Phi = 4 pi I, A = 4 pi R^2. Must show that value (z-test on 4 x 4 blocks) and float32
     equal to float64 statistically. max_depth 100: Russian roulette ends the paths. -->
<scene>
  <camera fov="179"><position x="0.3" y="0.2" z="0.1"/></camera>
  <light int="10"><position x="-0.5" y="0.4" z="0.3"/></light>
  <sphere radius="2">
    <surface><color r="0.5" g="0.5" b="0.5"/></surface>
  </sphere>
  <render width="32" height="24" integrator="path" spp="64" max_depth="100"/>
</scene>
