<!-- mask with constant opacity: a sphere (twosided, opacity 0.4) whose inside shows
     through it, and a checkered card (opacity 0.6) in front of an area light; max_depth
     3, so that the null interactions' count toward it shows. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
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
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.5"/></bsdf></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.15, 0.17, 0.2"/></emitter>
    <shape type="sphere">
        <point name="center" x="-0.6" y="-0.3" z="0.2"/><float name="radius" value="0.7"/>
        <bsdf type="mask"><float name="opacity" value="0.4"/>
            <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.3, 0.2"/></bsdf></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.6" z="1"/><rotate y="1" angle="-25"/><translate x="0.8" y="-0.3" z="0.4"/></transform>
        <bsdf type="mask"><float name="opacity" value="0.6"/>
            <bsdf type="twosided"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
                <transform name="to_uv"><scale x="4" y="4"/></transform></texture></bsdf></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.6" y="0.7" z="1"/><rotate y="1" angle="-25"/><translate x="1.1" y="-0.3" z="-0.3"/></transform>
        <emitter type="area"><rgb name="radiance" value="3, 2.5, 2"/></emitter>
    </shape>
</scene>
