<!-- A smooth PLY mesh and a flat OBJ box on a floor under a constant environment:
     Mitsuba 3's format (an include, references, defaults), read by rtref exactly. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <include filename="mesh-materials.xml"/>
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world"><lookat origin="-1.5, 2, 3" target="0, -0.2, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/><integer name="height" value="40"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-0.7"/></transform>
        <ref id="mix"/>
    </shape>
    <shape type="ply">
        <string name="filename" value="ico.ply"/>
        <transform name="to_world"><scale value="0.6"/><translate x="0.5" y="-0.1"/></transform>
        <ref id="clay"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="box.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world"><rotate y="1" angle="30"/><scale value="0.8"/><translate x="-0.7" y="-0.3" z="0.2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.6, 0.3"/></bsdf>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="1.0, 0.95, 0.9"/></emitter>
</scene>
