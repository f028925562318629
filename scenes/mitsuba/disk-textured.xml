<!-- A textured disk: Mitsuba's polar uv (r, phi / 2 pi) under a checkerboard (cells of
     1/2 in r and 1/10 of a turn), seen at an angle above a floor. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1.5, 3.5" target="0, -0.2, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/><integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.45"/></bsdf></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1" y="2.5" z="2"/><rgb name="intensity" value="8, 7.5, 7"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.2, 0.22, 0.25"/></emitter>
    <shape type="disk">
        <transform name="to_world"><scale value="0.9"/><rotate x="1" angle="-60"/><translate y="-0.2"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.8, 0.7, 0.2"/><rgb name="color1" value="0.1, 0.2, 0.6"/>
                <transform name="to_uv"><scale x="2" y="10"/></transform>
            </texture>
        </bsdf></bsdf>
    </shape>
</scene>
