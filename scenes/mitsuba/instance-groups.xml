<!-- Two shape groups instanced three times: a sphere and a cube placed by rotations and a
     uniform scale, and a cube placed by a non-uniform scale and a shear (exact on a mesh,
     which rtref keeps in world space). -->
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
    <shape type="shapegroup" id="pair">
        <shape type="sphere">
            <point name="center" x="0" y="0.3" z="0"/><float name="radius" value="0.3"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.2, 0.1"/></bsdf>
        </shape>
        <shape type="cube">
            <transform name="to_world"><scale value="0.2"/><translate x="0.55" y="0.2"/></transform>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.6, 0.3"/></bsdf>
        </shape>
    </shape>
    <shape type="shapegroup" id="slab">
        <shape type="cube"><bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.3, 0.8"/></bsdf></shape>
    </shape>
    <shape type="instance">
        <ref id="pair"/>
        <transform name="to_world"><rotate y="1" angle="30"/><translate x="-1.1" y="-1" z="0.2"/></transform>
    </shape>
    <shape type="instance">
        <ref id="pair"/>
        <transform name="to_world"><scale value="0.8"/><rotate y="1" angle="-70"/><translate x="0.2" y="-1" z="1"/></transform>
    </shape>
    <shape type="instance">
        <ref id="slab"/>
        <transform name="to_world">
            <matrix value="0.5 0.15 0 0  0 0.3 0 0  0.1 0 0.25 0  0 0 0 1"/>
            <rotate y="1" angle="20"/><translate x="0.9" y="-0.7" z="-0.5"/>
        </transform>
    </shape>
</scene>
