<!-- Textured microfacet roughness: a rough gold sphere whose alpha is a colour bitmap
     (its luminance, Mitsuba's eval_1), an anisotropic aluminium sphere whose alpha_u and
     alpha_v are swapped checkerboards of floats, and a rough glass sphere whose alpha is
     a checkerboard of 0 (clamped to 1e-4, nearly smooth) and 0.4. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1.3, 4" target="0, -0.3, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/><integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.7, 0.7, 0.6"/><rgb name="color1" value="0.2, 0.25, 0.3"/>
                <transform name="to_uv"><scale x="6" y="6"/></transform></texture>
        </bsdf></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.32, 0.35"/></emitter>
    <shape type="sphere">
        <point name="center" x="-1.1" y="-0.45" z="0"/><float name="radius" value="0.55"/>
        <bsdf type="roughconductor"><string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <texture type="bitmap" name="alpha"><string name="filename" value="bitmap-ramp.png"/>
                <transform name="to_uv"><scale x="2" y="1"/></transform></texture>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="-0.45" z="0"/><float name="radius" value="0.55"/>
        <bsdf type="roughconductor"><string name="material" value="Al"/>
            <string name="distribution" value="beckmann"/>
            <texture type="checkerboard" name="alpha_u"><float name="color0" value="0.05"/>
                <float name="color1" value="0.4"/><transform name="to_uv"><scale x="6" y="3"/></transform></texture>
            <texture type="checkerboard" name="alpha_v"><float name="color0" value="0.4"/>
                <float name="color1" value="0.05"/><transform name="to_uv"><scale x="6" y="3"/></transform></texture>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.1" y="-0.45" z="0"/><float name="radius" value="0.55"/>
        <bsdf type="roughdielectric"><string name="distribution" value="ggx"/>
            <texture type="checkerboard" name="alpha"><float name="color0" value="0"/>
                <float name="color1" value="0.4"/><transform name="to_uv"><scale x="4" y="2"/></transform></texture>
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
</scene>
