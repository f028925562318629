<!-- A spot light projecting a 6 x 4 image (spot-texture.png, written by spot-texture.py)
     on a floor and a diffuse sphere, beside an untextured spot. The lookat's up vector
     turns the image about the beam, so its orientation is the frame's, not the axis's. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0.3, 2.2, 3.2" target="0, -0.8, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="40"/><integer name="height" value="30"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.5" y="-0.6" z="0.3"/><float name="radius" value="0.4"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
    </shape>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="0.2, 2.5, 0.4" target="0, -1, 0" up="1, 0, 0.4"/></transform>
        <float name="cutoff_angle" value="26"/><float name="beam_width" value="18"/>
        <rgb name="intensity" value="9, 8, 7"/>
        <texture type="bitmap" name="texture">
            <string name="filename" value="spot-texture.png"/>
        </texture>
    </emitter>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="-1.5, 1.5, 1" target="-0.8, -1, -0.5" up="0, 1, 0"/></transform>
        <float name="cutoff_angle" value="15"/>
        <rgb name="intensity" value="3, 3, 4"/>
    </emitter>
</scene>
