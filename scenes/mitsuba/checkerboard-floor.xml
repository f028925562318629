<!-- checkerboard reflectances: a floor of 6 x 6 cells (to_uv scaled and offset), a
     rotated sphere with Mitsuba's default colours 8 x 4 times around, and a rectangle
     with a bitmap read by nearest texels. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0.6, 1.2, 4" target="0, -0.4, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/><integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
            <rgb name="color0" value="0.8, 0.7, 0.3"/><rgb name="color1" value="0.1, 0.2, 0.4"/>
            <transform name="to_uv"><scale x="3" y="3"/><translate x="0.3" y="0.1"/></transform>
        </texture></bsdf></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.15, 0.17, 0.2"/></emitter>
    <shape type="sphere">
        <transform name="to_world"><scale value="0.7"/><rotate x="1" angle="-70"/><rotate y="1" angle="40"/><translate x="-0.5" y="-0.3" z="0"/></transform>
        <bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
            <transform name="to_uv"><scale x="8" y="4"/></transform>
        </texture></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.6" y="0.45" z="1"/><rotate y="1" angle="-25"/><translate x="0.8" y="-0.45" z="-0.3"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">
            <string name="filename" value="bitmap-ramp.png"/><string name="filter_type" value="nearest"/>
            <transform name="to_uv"><scale x="0.5" y="1.5"/><translate x="0.25" y="0.1"/></transform>
        </texture></bsdf></bsdf>
    </shape>
</scene>
