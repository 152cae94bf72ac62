"""Coupled stability of the flow (docs/flow.md, "Coupled stability"): spectral radius of the host's
linearised one-step map, explicit split against the implicit step.

The soft elastic column of the limit (configs/column_elastic.toml with G 5 MPa, vertical, drained
top), after its geostatic equilibrium: one model step is affine in (nodal velocities, material
stress, overlay stresses, pore pressures) for a linear elastic skeleton; its Jacobian (finite
differences, one column per state entry) has spectral radius <= 1 when the scheme is stable. The
explicit split's growing mode is fitted to the modal map of docs/flow.md (its A = alpha^2 M dt^2 / m).

    PYTHONPATH=. OMP_NUM_THREADS=1 .venv/bin/python -m studies.flow_coupled_stability   (about 1 min)
    ... --smoke      # the k 1e-2 m/s, G 5 MPa case alone (the CI's smoke test)
"""
from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np

from fvm.spec import config
from fvm.site.column import build_model

REPO = Path(__file__).resolve().parents[1]
CASES = [(1e-3, 5e6, "pressure"), (2e-3, 5e6, "pressure"), (2.2e-3, 5e6, "pressure"), (2.4e-3, 5e6, "pressure"),
         (2.55e-3, 5e6, "pressure"), (2.8e-3, 5e6, "pressure"),
         (3e-3, 5e6, "pressure"), (1e-2, 5e6, "pressure"), (1e-1, 5e6, "pressure"), (1e-2, 5e6, "tied"),
         (1e-2, 80e6, "pressure")]


def soft_column(k, shear_modulus, lateral, scheme):
    text = (REPO / "configs" / "column_elastic.toml").read_text().replace('direction = "x"', 'direction = "z"')
    text = text.replace("shear_modulus = 80e6", f"shear_modulus = {shear_modulus}")
    text = text.replace('lateral = "tied"', f'lateral = "{lateral}"').replace(
        "biot_coefficient = 1.0\n", f'biot_coefficient = 1.0\ndrainage = "flow"\npermeability = {k}\ndrained = ["zmax"]\n')
    c = config.parse(tomllib.loads(text), base_dir=REPO / "configs")
    model = build_model(c)
    model.hydro.scheme = scheme
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    return model


def _fields(model):
    return [(model, "v"), (model.material, "stress"), (model, "tet_stress"), (model.hydro, "pore_pressure")]


def linearised_step(model) -> np.ndarray:
    """Jacobian of one step over the state entries that move (finite differences, exact for a linear map)."""
    fields = _fields(model)
    sizes = [getattr(o, a).size for o, a in fields]
    steps = np.concatenate([np.full(n, h) for n, h in zip(sizes, (1e-6, 1.0, 1.0, 1.0))])
    saved = model.state()

    def step(x):
        model.restore(saved)
        offset = 0
        for (owner, name), n in zip(fields, sizes):
            setattr(owner, name, x[offset:offset + n].reshape(getattr(owner, name).shape).copy())
            offset += n
        model.step()
        return np.concatenate([getattr(o, a).ravel() for o, a in fields])

    model.restore(saved)
    x0 = np.concatenate([getattr(o, a).ravel() for o, a in fields])
    f0 = step(x0)
    J = np.empty((x0.size, x0.size))
    for i in range(x0.size):
        x = x0.copy()
        x[i] += steps[i]
        J[:, i] = (step(x) - f0) / steps[i]
    model.restore(saved)
    moving = (np.abs(J).sum(0) + np.abs(J).sum(1)) > 0
    return J[np.ix_(moving, moving)]


def modal_A(eigenvalue, f, b_over_a):
    """A of the modal map (docs/flow.md) with the eigenvalue ``eigenvalue`` at relaxation f, B = b_over_a A."""
    grid = np.linspace(0.01, 4.0, 40_000)
    B = b_over_a * grid
    P = (grid * eigenvalue ** 2 - grid * eigenvalue - B * f * eigenvalue + B * eigenvalue ** 2 - f * eigenvalue ** 2
         + 2 * f * eigenvalue - f + eigenvalue ** 3 - 2 * eigenvalue ** 2 + eigenvalue)
    return float(grid[np.argmin(np.abs(P))])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="one case (the CI's smoke test)")
    a = ap.parse_args(argv)
    print("k (m/s) | G (MPa) | lateral | dt (s) | dt / diffusion limit | spectral radius: explicit split | implicit step")
    for k, shear, lateral in [(1e-2, 5e6, "pressure")] if a.smoke else CASES:
        radius = {}
        for scheme in ("explicit", "implicit"):
            model = soft_column(k, shear, lateral, scheme)
            ev = np.linalg.eigvals(linearised_step(model))
            radius[scheme] = ev[np.argmax(np.abs(ev))]
        ratio = model.dt / model.hydro.diffusion_limit()
        print(f"{k:g} | {shear / 1e6:g} | {lateral} | {model.dt:.3e} | {ratio:.3f} | {abs(radius['explicit']):.4f} "
              f"({radius['explicit'].real:+.4f}) | {abs(radius['implicit']):.4f}", flush=True)
        if lateral == "pressure" and shear == 5e6 and k == 1e-2:
            n = int(np.ceil(ratio))
            f = (1 - ratio / n) ** n
            bulk = model.material.moduli()[0][0]
            a = modal_A(radius["explicit"].real, f, bulk / (model.hydro.biot_modulus[0]))
            print(f"   modal fit of the growing mode: f = {f:.4f}, A = {a:.3f}; explicit threshold f < A/2 - 1 = "
                  f"{a / 2 - 1:.3f}, one sub-step: dt / diffusion limit > {2 - a / 2:.3f}")


if __name__ == "__main__":
    main()
