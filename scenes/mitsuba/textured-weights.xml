<!-- Textured mixture weights: a blendbsdf whose weight is a colour bitmap (its
     luminance, Mitsuba's eval_1) between a red diffuse lobe and a rough gold conductor,
     and a mask whose opacity is a checkerboard of floats (eval_1 swaps its colours), in
     front of an area light. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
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
        <bsdf type="twosided"><bsdf type="blendbsdf">
            <texture type="bitmap" name="weight"><string name="filename" value="bitmap-ramp.png"/>
                <transform name="to_uv"><scale x="2" y="1"/></transform></texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.2, 0.1"/></bsdf>
            <bsdf type="roughconductor"><string name="material" value="Au"/>
                <string name="distribution" value="ggx"/><float name="alpha" value="0.2"/></bsdf>
        </bsdf></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.6" z="1"/><rotate y="1" angle="-25"/><translate x="0.8" y="-0.3" z="0.4"/></transform>
        <bsdf type="mask">
            <texture type="checkerboard" name="opacity">
                <float name="color0" value="0.15"/><float name="color1" value="0.9"/>
                <transform name="to_uv"><scale x="3" y="3"/></transform></texture>
            <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.5, 0.8"/></bsdf></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.6" y="0.7" z="1"/><rotate y="1" angle="-25"/><translate x="1.1" y="-0.3" z="-0.3"/></transform>
        <emitter type="area"><rgb name="radiance" value="3, 2.5, 2"/></emitter>
    </shape>
</scene>
