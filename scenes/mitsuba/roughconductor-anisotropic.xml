<!-- Anisotropic rough conductors (alpha_u along the shading frame's tangent, dp/du made
     normal to n; alpha_v across it): a rotated Beckmann aluminium sphere (alpha_u 0.05,
     alpha_v 0.3, as Mitsuba's documentation scene), a GGX gold UV-sphere mesh (alpha_u 0.4,
     alpha_v 0.06: its tangent from the UVs) and an anisotropic rough dielectric
     icosphere without UVs (GGX, alpha_u 0.05, alpha_v 0.3), on a diffuse floor under a
     point light and a dim environment. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1.2, 4" target="0, -0.3, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/><integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.5"/></bsdf></bsdf>
    </shape>
    <shape type="sphere">
        <transform name="to_world"><scale value="0.6"/><rotate x="1" angle="-60"/><rotate z="1" angle="30"/><translate x="-0.9" y="-0.4"/></transform>
        <bsdf type="roughconductor"><string name="material" value="Al"/>
            <string name="distribution" value="beckmann"/>
            <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/></bsdf>
    </shape>
    <shape type="obj"><string name="filename" value="normalmap-uvsphere.obj"/>
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="-70"/><rotate y="1" angle="40"/><translate x="0.55" y="-0.5" z="-0.3"/></transform>
        <bsdf type="roughconductor"><string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.4"/><float name="alpha_v" value="0.06"/></bsdf>
    </shape>
    <shape type="ply"><string name="filename" value="ico.ply"/>
        <transform name="to_world"><scale value="0.3"/><translate x="0.5" y="-0.7" z="0.9"/></transform>
        <bsdf type="roughdielectric"><string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/>
            <float name="int_ior" value="1.5"/></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.32, 0.35"/></emitter>
</scene>
