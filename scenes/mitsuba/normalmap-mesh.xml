<!-- normalmap on a smooth mesh (its frame: the interpolated normal and dp/du from UVs):
     normalmap-sphere.xml with its sphere as a mesh of 24 x 12 quads,
     the normals 6 x 3 times around; a rectangle around a rough conductor; without Mitsuba's
     shadowing term, which rtref does not have. -->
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
    <shape type="obj"><string name="filename" value="normalmap-uvsphere.obj"/>
        <transform name="to_world"><scale value="0.8"/><rotate x="1" angle="-70"/><rotate y="1" angle="40"/><translate x="-0.4" y="-0.2" z="0.2"/></transform>
        <bsdf type="normalmap">
            <boolean name="use_shadowing_function" value="false"/>
            <texture type="bitmap" name="normalmap"><string name="filename" value="normalmap-waves.png"/>
                <boolean name="raw" value="true"/>
                <transform name="to_uv"><scale x="6" y="3"/></transform></texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.5, 0.3"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.6" y="0.6" z="1"/><rotate y="1" angle="-35"/><rotate x="1" angle="-15"/><translate x="0.9" y="-0.35" z="-0.2"/></transform>
        <bsdf type="normalmap">
            <boolean name="use_shadowing_function" value="false"/>
            <texture type="bitmap" name="normalmap"><string name="filename" value="normalmap-waves.png"/>
                <boolean name="raw" value="true"/>
                <transform name="to_uv"><scale x="2" y="2"/><translate x="0.1" y="0.3"/></transform></texture>
            <bsdf type="twosided"><bsdf type="roughconductor"><float name="alpha" value="0.3"/>
                <string name="distribution" value="ggx"/></bsdf></bsdf>
        </bsdf>
    </shape>
</scene>
