<!-- Anisotropic rough conductors under a bumpmap and a normalmap, whose tangents Mitsuba
     3.9.1 builds its own ways (rtref.materials.shading.mapped_tangent): a Beckmann
     aluminium sphere (alpha_u 0.05, alpha_v 0.3) under bumpmap-sphere.xml's heights, and a
     GGX gold mesh sphere with interpolated normals (alpha_u 0.4, alpha_v 0.06) under
     normalmap-mesh.xml's normals, on a diffuse floor under a point light and a dim
     environment; without Mitsuba's shadowing term, which rtref does not have. -->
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
        <point name="center" x="-0.7" y="-0.2" z="0.3"/><float name="radius" value="0.7"/>
        <bsdf type="bumpmap">
            <float name="scale" value="0.12"/>
            <boolean name="use_shadowing_function" value="false"/>
            <texture type="bitmap"><string name="filename" value="bumpmap-noise.png"/>
                <transform name="to_uv"><scale x="4" y="2"/></transform></texture>
            <bsdf type="roughconductor"><string name="material" value="Al"/>
                <string name="distribution" value="beckmann"/>
                <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/></bsdf>
        </bsdf>
    </shape>
    <shape type="obj"><string name="filename" value="normalmap-uvsphere.obj"/>
        <transform name="to_world"><scale value="0.55"/><rotate x="1" angle="-70"/><rotate y="1" angle="40"/><translate x="0.8" y="-0.45" z="0.1"/></transform>
        <bsdf type="normalmap">
            <boolean name="use_shadowing_function" value="false"/>
            <texture type="bitmap" name="normalmap"><string name="filename" value="normalmap-waves.png"/>
                <boolean name="raw" value="true"/>
                <transform name="to_uv"><scale x="6" y="3"/></transform></texture>
            <bsdf type="roughconductor"><string name="material" value="Au"/>
                <string name="distribution" value="ggx"/>
                <float name="alpha_u" value="0.4"/><float name="alpha_v" value="0.06"/></bsdf>
        </bsdf>
    </shape>
</scene>
