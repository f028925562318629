<!-- Near-smooth rough dielectrics (alpha 1e-4, Mitsuba's clamp: a textured alpha of 0):
     a Beckmann glass sphere with visible normals sampled and a Beckmann water sphere
     with Walter's sampler (sample_visible false), before a floor and a blue wall, under
     a point light and a dim environment. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="8"/></integrator>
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
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><translate z="-1.5"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.5, 0.7"/></bsdf></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.9" y="-0.4" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="roughdielectric"><string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.0001"/><float name="int_ior" value="1.5"/>
            <float name="ext_ior" value="1.0"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.5" y="-0.5" z="-0.3"/><float name="radius" value="0.5"/>
        <bsdf type="roughdielectric"><string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.0001"/><string name="int_ior" value="water"/>
            <boolean name="sample_visible" value="false"/></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.32, 0.35"/></emitter>
</scene>
