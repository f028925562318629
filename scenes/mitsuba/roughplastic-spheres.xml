<!-- Mitsuba's rough plastics: a GGX red plastic (alpha 0.15), a Beckmann nonlinear green
     one with a tinted coat (alpha 0.4, int_ior 1.6, sample_visible false) and a blend
     of a GGX blue plastic (alpha 0.3, 0.7) with a yellow diffuse lobe (0.3), on a
     diffuse floor under a point light and a dim environment. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1.2, 4" target="0, -0.3, 0" up="0, 1, 0"/></transform>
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
    <shape type="sphere">
        <point name="center" x="-0.9" y="-0.4" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="roughplastic"><string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.8, 0.1, 0.1"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.5" y="-0.5" z="-0.3"/><float name="radius" value="0.5"/>
        <bsdf type="roughplastic"><string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.4"/><float name="int_ior" value="1.6"/>
            <boolean name="nonlinear" value="true"/><boolean name="sample_visible" value="false"/>
            <rgb name="diffuse_reflectance" value="0.2, 0.7, 0.3"/>
            <rgb name="specular_reflectance" value="0.9, 0.9, 0.6"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.6" y="-0.75" z="0.9"/><float name="radius" value="0.25"/>
        <bsdf type="blendbsdf"><float name="weight" value="0.3"/>
            <bsdf type="roughplastic"><string name="distribution" value="ggx"/>
                <float name="alpha" value="0.3"/>
                <rgb name="diffuse_reflectance" value="0.1, 0.2, 0.8"/></bsdf>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.7, 0.1"/></bsdf></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.32, 0.35"/></emitter>
</scene>
