<!-- Mitsuba's smooth plastic: a red sphere (default polypropylene coat), a blue one with
     nonlinear colour shifts and a denser coat, and a grey two-sided plastic floor, under a
     point light and a dim environment. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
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
        <bsdf type="twosided"><bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.4, 0.4, 0.35"/></bsdf></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.8" y="-0.4" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.8, 0.15, 0.1"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.6" y="-0.5" z="-0.2"/><float name="radius" value="0.5"/>
        <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.1, 0.3, 0.9"/>
            <float name="int_ior" value="1.9"/><boolean name="nonlinear" value="true"/>
            <rgb name="specular_reflectance" value="0.8, 0.9, 1.0"/></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.32, 0.35"/></emitter>
</scene>
