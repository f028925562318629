<!-- Materials that mesh.xml includes and refers to by id. -->
<scene version="3.0.0">
    <bsdf type="diffuse" id="clay"><rgb name="reflectance" value="0.7, 0.5, 0.3"/></bsdf>
    <bsdf type="blendbsdf" id="mix">
        <float name="weight" value="0.4"/>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.4, 0.8"/></bsdf></bsdf>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.9, 0.9, 0.9"/></bsdf></bsdf>
    </bsdf>
</scene>
