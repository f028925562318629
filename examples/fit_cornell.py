"""Recover a Cornell box's left wall colour and its back wall's texture from a target
image, by gradient descent through rtref's differentiable path tracer.

The target is rendered from ``cornell-textured.xml`` with the true values (a red left
wall, an 8 x 8 coloured texture on the back wall). The optimisation starts from a grey
wall and a grey texture, renders at a few samples per pixel, takes the mean squared error
against the target, back-propagates it (reverse mode, path replay; the residual from an
independent render, so that the gradient is unbiased) and steps with Adam.
Writes ``fit_cornell_loss.png`` (the loss per iteration) and ``fit_cornell.png`` (target,
start and result side by side) next to this file and prints the recovered values.

    .venv/bin/python examples/fit_cornell.py [--iterations 120]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import rtref  # first: picks a working libLLVM
from rtref.core.backend import dr

HERE = Path(__file__).parent
TRUE_COLOR = (0.75, 0.15, 0.12)
WALL, TEXTURE = "left.surface.color", "back.surface.texture.data"


def make_textures() -> None:
    """The true 8 x 8 texture (a smooth colour pattern) and the grey start."""
    from PIL import Image

    (HERE / "textures").mkdir(exist_ok=True)
    y, x = np.mgrid[0:8, 0:8] / 7.0
    rgb = np.stack([0.2 + 0.6 * x, 0.2 + 0.6 * y, 0.8 - 0.6 * x * y], -1)
    Image.fromarray((rgb * 255 + 0.5).astype(np.uint8)).save(HERE / "textures" / "target.png")
    grey = np.full((8, 8, 3), 128, np.uint8)
    Image.fromarray(grey).save(HERE / "textures" / "grey.png")


def scene_text(wall: tuple, texture: str) -> str:
    text = (HERE / "cornell-textured.xml").read_text()
    return (text.replace('r="0.75" g="0.15" b="0.12"', 'r="{}" g="{}" b="{}"'.format(*wall))
            .replace("textures/target.png", texture))


class Adam:
    """Adam (Kingma and Ba 2015) on a dict of Dr.Jit arrays, values kept in [0, 1]."""

    def __init__(self, lr: float, beta1: float = 0.9, beta2: float = 0.999):
        self.lr, self.b1, self.b2, self.t = lr, beta1, beta2, 0
        self.m, self.v = {}, {}

    def step(self, params, keys) -> None:
        self.t += 1
        for k in keys:
            g = dr.detach(dr.grad(params[k]))
            m = self.m.get(k, dr.zeros(type(g), dr.shape(g)))
            v = self.v.get(k, dr.zeros(type(g), dr.shape(g)))
            m = self.b1 * m + (1 - self.b1) * g
            v = self.b2 * v + (1 - self.b2) * g * g
            self.m[k], self.v[k] = m, v
            m_hat = m / (1 - self.b1**self.t)
            v_hat = v / (1 - self.b2**self.t)
            x = dr.detach(params[k]) - self.lr * m_hat / (dr.sqrt(v_hat) + 1e-8)
            x = dr.clip(x, 0.0, 1.0)
            dr.eval(x, m, v)
            params[k] = x
            dr.enable_grad(params[k])
        params.update()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=150)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--lr", type=float, default=0.03)
    args = ap.parse_args()
    make_textures()
    kw = dict(integrator="path", width=64, height=48, max_depth=4)

    target_scene = rtref.loads(scene_text(TRUE_COLOR, "textures/target.png"), base_dir=HERE)
    target = rtref.render(target_scene, spp=256, seed=1000, **kw)
    true_tex = np.asarray(rtref.traverse(target_scene)[TEXTURE])

    scene = rtref.loads(scene_text((0.5, 0.5, 0.5), "textures/grey.png"), base_dir=HERE)
    params = rtref.traverse(scene)
    start = np.asarray(rtref.render(scene, spp=64, seed=1, **kw))
    for k in (WALL, TEXTURE):
        dr.enable_grad(params[k])
    opt = Adam(args.lr)
    losses = []
    wall_err, tex_err = [], []
    for it in range(args.iterations):
        # The gradient of E[(I - T)^2] is 2 (E[I] - T) E[dI]: the residual and the
        # derivative come from independent renders (seeds 2 it and 2 it + 1), else the
        # noise of I correlates with that of dI and biases the fit (Mitsuba's seed_grad).
        residual = dr.detach(rtref.render(scene, spp=args.spp, seed=2 * it, **kw)) - target
        img = rtref.render(scene, spp=args.spp, seed=2 * it + 1, **kw)
        dr.backward(dr.mean(2.0 * dr.ravel(residual) * dr.ravel(img)))
        opt.step(params, (WALL, TEXTURE))
        losses.append(float(dr.mean(dr.square(dr.ravel(residual)))[0]))
        c = np.asarray(dr.detach(params[WALL])).ravel()
        wall_err.append(float(np.abs(c - TRUE_COLOR).max()))
        tex_err.append(float(np.sqrt(np.mean((np.asarray(dr.detach(params[TEXTURE]))
                                              - true_tex) ** 2))))
        if it % 10 == 0 or it == args.iterations - 1:
            print(f"iteration {it:4d}: loss {losses[-1]:.3e}, wall colour "
                  f"({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}), texture RMS error {tex_err[-1]:.4f}")

    for k in (WALL, TEXTURE):
        dr.disable_grad(params[k])
    result = np.asarray(rtref.render(scene, spp=64, seed=2, **kw))
    wall = np.asarray(params[WALL]).ravel()
    tex = np.asarray(params[TEXTURE])
    print(f"wall colour: recovered ({wall[0]:.3f}, {wall[1]:.3f}, {wall[2]:.3f}), true "
          f"{TRUE_COLOR}")
    print(f"texture: RMS error {np.sqrt(np.mean((tex - true_tex) ** 2)):.4f} (start "
          f"{np.sqrt(np.mean((0.5 ** 2.2 - true_tex) ** 2)):.4f}, linear values)")
    plot(losses, wall_err, tex_err, [np.asarray(target), start, result])


def plot(losses, wall_err, tex_err, images) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rtref.io.srgb import srgb_encode

    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.semilogy(losses, label="loss: MSE of a render against the target")
    ax.semilogy(wall_err, label="wall colour: largest channel error")
    ax.semilogy(tex_err, label="texture: RMS texel error")
    ax.set_xlabel("iteration")
    ax.legend(fontsize=8)
    ax.set_title("Fitting a Cornell box's wall colour and texture")
    fig.tight_layout()
    fig.savefig(HERE / "fit_cornell_loss.png", dpi=100)
    fig, axes = plt.subplots(1, 3, figsize=(9, 2.6))
    for a, img, title in zip(axes, images, ("target", "start", "result"), strict=True):
        a.imshow(np.clip(srgb_encode(np.clip(img, 0, 1)), 0, 1))
        a.set_title(title)
        a.axis("off")
    fig.tight_layout()
    fig.savefig(HERE / "fit_cornell.png", dpi=100)


if __name__ == "__main__":
    main()
