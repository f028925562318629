"""The scene on the device: Dr.Jit arrays of its primitives, materials, lights, camera and
emitters (scene.py), and what it calls for (effects.py), from which kernels are traced."""
