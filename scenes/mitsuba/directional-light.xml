<!-- A floor, a back wall and a diffuse sphere under two directional lights: one given by
     its direction, one by a rotating to_world (its +z is where the light travels). -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0.4, 1.4, 4" target="0, -0.5, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="40"/><integer name="height" value="30"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.5"/></bsdf></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><translate y="0" z="-1.5"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.3" y="-0.5" z="0"/><float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.3, 0.2"/></bsdf>
    </shape>
    <emitter type="directional">
        <vector name="direction" x="-0.6" y="-1" z="-0.5"/>
        <rgb name="irradiance" value="2, 1.8, 1.5"/>
    </emitter>
    <emitter type="directional">
        <transform name="to_world"><rotate x="1" angle="120"/><rotate y="1" angle="40"/></transform>
        <rgb name="irradiance" value="0.3, 0.4, 0.6"/>
    </emitter>
</scene>
