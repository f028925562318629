<!-- Two spot lights on a floor, a back wall and a diffuse sphere: one with its cutoff
     and beam width given, one with Mitsuba's defaults (20 degrees, beam 3/4 of it) and a
     uniformly scaled to_world (the same light). rtref reads both exactly. -->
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
    <emitter type="spot">
        <transform name="to_world"><lookat origin="1.2, 2, 1.5" target="-0.2, -1, 0" up="0, 1, 0"/></transform>
        <float name="cutoff_angle" value="35"/><float name="beam_width" value="22"/>
        <rgb name="intensity" value="12, 10, 8"/>
    </emitter>
    <emitter type="spot">
        <transform name="to_world"><scale value="2"/><lookat origin="-1.2, 1.5, 0.5" target="-1, -1, -0.8" up="0, 1, 0"/></transform>
        <rgb name="intensity" value="4, 6, 9"/>
    </emitter>
</scene>
