<!-- Textured plastic bases: a plastic sphere with the image once around (nonlinear), a
     rough plastic sphere with the image scaled by to_uv, and a two-sided plastic
     rectangle with a checkerboard, under a point light and a dim environment. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0.3, 1.2, 4" target="0, -0.4, 0" up="0, 1, 0"/></transform>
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
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.15, 0.17, 0.2"/></emitter>
    <shape type="sphere">
        <transform name="to_world"><scale value="0.6"/><rotate x="1" angle="-70"/><rotate y="1" angle="40"/><translate x="-0.9" y="-0.4" z="0"/></transform>
        <bsdf type="plastic"><boolean name="nonlinear" value="true"/>
            <texture type="bitmap" name="diffuse_reflectance"><string name="filename" value="bitmap-ramp.png"/></texture></bsdf>
    </shape>
    <shape type="sphere">
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="-60"/><rotate y="1" angle="-30"/><translate x="0.3" y="-0.5" z="0.4"/></transform>
        <bsdf type="roughplastic"><string name="distribution" value="ggx"/><float name="alpha" value="0.2"/>
            <texture type="bitmap" name="diffuse_reflectance"><string name="filename" value="bitmap-ramp.png"/>
                <transform name="to_uv"><scale x="2" y="1.5"/></transform></texture></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.4" z="1"/><rotate y="1" angle="-30"/><translate x="1.1" y="-0.55" z="-0.5"/></transform>
        <bsdf type="twosided"><bsdf type="plastic"><float name="int_ior" value="1.7"/>
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.9, 0.2, 0.1"/><rgb name="color1" value="0.1, 0.3, 0.8"/>
                <transform name="to_uv"><scale x="3" y="3"/></transform></texture></bsdf></bsdf>
    </shape>
</scene>
