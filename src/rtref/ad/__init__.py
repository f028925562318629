"""Differentiable rendering: the scene's parameters (params.py, ``rtref.traverse``) and the
render as a Dr.Jit custom operation (render_op.py)."""
