<!-- A glass sphere, a mirror sphere and a diffuse one on a floor under a point light and
     a dim environment: Mitsuba 3's format, read by rtref exactly. The field of view is
     vertical (fov_axis y) and the view asymmetric, which checks the camera's mapping. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="35"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world"><lookat origin="1, 0.8, 4" target="0, -0.4, 0" up="0, 1, 0"/></transform>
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
    <shape type="sphere">
        <point name="center" x="-0.7" y="-0.4" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="dielectric"><float name="int_ior" value="1.5"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.7" y="-0.5" z="-0.4"/><float name="radius" value="0.5"/>
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <shape type="sphere">
        <transform name="to_world"><scale value="0.3"/><rotate z="1" angle="30"/><translate x="0.2" y="-0.7" z="0.9"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.2, 0.1"/></bsdf>
    </shape>
    <emitter type="point"><point name="position" x="1.5" y="2.5" z="2"/><rgb name="intensity" value="10, 9, 8"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.15, 0.17, 0.2"/></emitter>
</scene>
