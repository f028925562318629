<!-- A Cornell-like box of rectangles and cubes lit by a small area light: Mitsuba 3's
     format, read by rtref exactly (twosided walls, closed cubes, a box pixel filter). -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="32"/>
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0, 0, 3.6" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="twosided" id="white"><bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.75, 0.7"/></bsdf></bsdf>
    <bsdf type="twosided" id="red"><bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.15, 0.1"/></bsdf></bsdf>
    <bsdf type="twosided" id="green"><bsdf type="diffuse"><rgb name="reflectance" value="0.15, 0.6, 0.1"/></bsdf></bsdf>
    <shape type="rectangle"><ref id="white"/><transform name="to_world"><rotate x="1" angle="-90"/><translate y="-1"/></transform></shape>
    <shape type="rectangle"><ref id="white"/><transform name="to_world"><rotate x="1" angle="90"/><translate y="1"/></transform></shape>
    <shape type="rectangle"><ref id="white"/><transform name="to_world"><translate z="-1"/></transform></shape>
    <shape type="rectangle"><ref id="red"/><transform name="to_world"><rotate y="1" angle="90"/><translate x="-1"/></transform></shape>
    <shape type="rectangle"><ref id="green"/><transform name="to_world"><rotate y="1" angle="-90"/><translate x="1"/></transform></shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.3"/><rotate x="1" angle="90"/><translate y="0.99"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="12, 11, 9"/></emitter>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale x="0.3" y="0.6" z="0.3"/><rotate y="1" angle="20"/><translate x="-0.4" y="-0.4" z="-0.3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale value="0.3"/><rotate y="1" angle="-15"/><translate x="0.4" y="-0.7" z="0.3"/></transform>
        <ref id="white"/>
    </shape>
</scene>
