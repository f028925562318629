"""The integrators (``registry.py`` lists them, ``base.py`` is their contract, ``common.py``
the light transport they share).

Names used in the kernels, here and in :mod:`rtref.photon`, :mod:`rtref.materials` and
:mod:`rtref.lpe.filter`:

========== ==============================================================================
``dev``    the device scene (:class:`rtref.device.scene.DeviceScene`), also ``scene``
``fx``     its effects: what the scene calls for (:class:`rtref.device.effects.Effects`)
``sh``     its shading: textures, bump maps, the shading normal (``materials.shading``)
``em``     its emitters: emitting surfaces and the environment (``device.emitters``)
``pf``     the light path filter of an expression (:class:`rtref.lpe.filter.PathFilter`)
``q``      a DFA state of the reversed expression (``q_d``, ``q_g``: after ``D``, ``G``)
``rng``    the lane's random stream (a PCG32), the integrator's sampler
``hit``    a closest hit (point ``p``, geometric normal ``n``, material row, uv)
``m``      the material row at a hit (:class:`rtref.materials.surface.Material`)
``ns``     the shading normal (bump-mapped where the surface has a bump map)
``wi``     the BSDF's and the path tracer's (Mitsuba's): the direction back along the
``wo``     ray that arrived (toward the eye), and the outgoing one (sampled, or toward a
           light). The photon passes write the photon literature's (Jensen's, pbrt's):
           ``wo`` toward the eye and ``wi`` the photon's arrival, so they call
           ``bsdf.eval(m, ns, wo, wi)``: the smooth lobes, the only ones evaluated
           there, are symmetric in their two directions
``bs``     a BSDF sample (direction ``wo``, ``weight`` = f cos / pdf, ``pdf``, ``delta``)
``es``     an emitter sample (point, ``Le``, ``pdf`` as a solid angle density)
``beta``   the path throughput; ``eta``: the product of relative IORs crossed
``Le``     emitted radiance; ``Ld``: direct light; ``L``: radiance gathered
``c_s``    the smooth lobes' share of a material's weight (``1 - c_s``: the delta lobes')
``kd ks``  the lobe weights: diffuse, Phong, mirror (``kr``), dielectric (``kt``)
``br``     a branch of Whitted's ray tree; ``vp``: SPPM's visible point
``u1 u2``  uniform numbers: the lobe choice, a 2D point for the direction
========== ==============================================================================
"""
