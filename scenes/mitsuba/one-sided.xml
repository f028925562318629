<!-- One-sided BSDFs (outside a twosided): black where the viewer, or the light, is
     behind the surface. A red card and a rough gold card turned away from the camera, a
     blue card facing it with the light behind it, a leaf-like mask (one-sided green
     diffuse, bitmap opacity) lit from the front; the floor is two-sided. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0, 1, 4" target="0, -0.2, 0" up="0, 1, 0"/></transform>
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
    <emitter type="point"><point name="position" x="0.5" y="2.0" z="1.5"/><rgb name="intensity" value="8, 7, 6"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.2, 0.22, 0.25"/></emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.6" z="1"/><rotate y="1" angle="160"/><translate x="-1.2" y="-0.3" z="0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.2, 0.1"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.4" y="0.5" z="1"/><rotate y="1" angle="200"/><translate x="0" y="-0.4" z="-0.6"/></transform>
        <bsdf type="roughconductor"><string name="material" value="Au"/><float name="alpha" value="0.3"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.45" y="0.5" z="1"/><rotate y="1" angle="-15"/><translate x="1.1" y="-0.4" z="-0.2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.4, 0.8"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.5" z="1"/><rotate x="1" angle="-30"/><translate x="0.2" y="0.1" z="0.9"/></transform>
        <bsdf type="mask">
            <texture type="bitmap" name="opacity"><string name="filename" value="bitmap-ramp.png"/></texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.7, 0.2"/></bsdf>
        </bsdf>
    </shape>
</scene>
