<!-- Mitsuba's thin dielectric: a window pane (a rectangle, glass of index 1.5) tilted in
     front of a diffuse sphere, and a thin-walled bubble (a sphere, index 1.33), on a
     diffuse floor under a point light and a dim environment: light passes straight
     through the sheets and each reflects R' = 2R / (1 + R). -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1.2, 4" target="0, -0.3, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="40"/><integer name="height" value="24"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.5"/></bsdf></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.6" y="-0.5" z="-0.6"/><float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.2, 0.1"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.7" y="0.6"/><rotate y="1" angle="35"/><translate x="-0.5" y="-0.4" z="0.5"/></transform>
        <bsdf type="thindielectric"><float name="int_ior" value="1.5"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.8" y="-0.5" z="0"/><float name="radius" value="0.5"/>
        <bsdf type="thindielectric"><float name="int_ior" value="1.33"/></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.32, 0.35"/></emitter>
</scene>
