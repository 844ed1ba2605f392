"""Small random loops shared by the tests (one definition, imported by each test module)."""

from __future__ import annotations

import numpy as np

from aw.core.loop import AWLoop, assemble_loop


def random_parts(seed: int = 4):
    """A random stable 3-state 2×2 plant with an inverse-DC-gain PI controller.

    Ap is shifted so that its spectral abscissa is ≤ −0.5; the PI gains are 0.2 G0⁻¹ and
    0.5 G0⁻¹ (decoupled at DC). Returns ``(plant, controller)`` as (A, B, C, D) tuples; the
    unsaturated loop is checked to be Hurwitz here.
    """
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((3, 3))
    Ap = M - (np.abs(np.linalg.eigvals(M)).max() + 0.5) * np.eye(3)
    Bp = rng.standard_normal((3, 2))
    Cp = rng.standard_normal((2, 3))
    G0 = -Cp @ np.linalg.solve(Ap, Bp)
    Ki, Kp = 0.5 * np.linalg.inv(G0), 0.2 * np.linalg.inv(G0)
    A = np.block([[Ap - Bp @ Kp @ Cp, Bp @ Ki], [-Cp, np.zeros((2, 2))]])
    assert np.linalg.eigvals(A).real.max() < -1e-3, "pick another seed"
    return (Ap, Bp, Cp, np.zeros((2, 2))), (np.zeros((2, 2)), np.eye(2), Ki, Kp)


def random_loop(seed: int = 4) -> AWLoop:
    """``random_parts(seed)`` assembled into the loop of eq. (9)."""
    plant, controller = random_parts(seed)
    return assemble_loop(plant, controller)
