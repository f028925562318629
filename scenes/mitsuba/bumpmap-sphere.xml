<!-- A bumpmap (bitmap heights, scale 0.12, the image 4 x 2 times around) over a diffuse
     sphere, without Mitsuba's shadowing term, which rtref does not have. -->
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
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.5"/></bsdf></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.15, 0.17, 0.2"/></emitter>
    <shape type="sphere">
        <point name="center" x="0" y="-0.1" z="0.5"/><float name="radius" value="0.9"/>
        <bsdf type="bumpmap">
            <float name="scale" value="0.12"/>
            <boolean name="use_shadowing_function" value="false"/>
            <texture type="bitmap"><string name="filename" value="bumpmap-noise.png"/>
                <transform name="to_uv"><scale x="4" y="2"/></transform></texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.5, 0.3"/></bsdf>
        </bsdf>
    </shape>
</scene>
