"""Small 3-vector / 3x3-matrix algebra on the last axes, written component by component.

XLA on CPU compiles a reduction over a size-3 axis (``jnp.sum(a * b, -1)``, ``a @ b``
on 3x3 stacks) into slow loop nests; spelled out per component the same arithmetic
fuses into one vectorised loop (about 10x faster in the planner's step). Every
function broadcasts over leading axes. (``matmul`` as columns broadcast against rows,
``a[..., :, k:k+1] * b[..., k:k+1, :]`` summed over k, traces 17 operations instead of 67
but ran the ``enveloping`` step 2.3x slower: docs/SPEED.md, "Sixth session".)
"""

from __future__ import annotations

import jax.numpy as jnp


def dot(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``(...,)`` the dot product of ``(..., 3)`` vectors."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def total(a: jnp.ndarray) -> jnp.ndarray:
    """``(...,)`` the sum over the last axis, added left to right.

    The order is fixed by the expression: ``jnp.sum`` is an XLA reduction, whose
    association XLA:CPU chooses by the batch's shape, so the same lane summed in batches
    of 4 and of 64 can differ in the last bit (docs/MODEL.md, "Numerics")."""
    out = a[..., 0]
    for i in range(1, a.shape[-1]):
        out = out + a[..., i]
    return out


def cross(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` the cross product."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return jnp.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def norm(a: jnp.ndarray, eps: float = 0.0) -> jnp.ndarray:
    """``(...,)`` Euclidean norm; ``eps`` keeps it differentiable and nonzero at 0."""
    return jnp.sqrt(dot(a, a) + eps * eps)


def unit(a: jnp.ndarray, eps: float = 1e-12) -> jnp.ndarray:
    """``a / |a|`` (with ``eps`` so a zero vector stays finite)."""
    return a / norm(a, eps)[..., None]


def matmul(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3, 3)`` product of 3x3 matrices."""
    # each entry sliced out once (the same products and sums, a smaller program to trace)
    a_ = [[a[..., i, k] for k in range(3)] for i in range(3)]
    b_ = [[b[..., k, j] for j in range(3)] for k in range(3)]
    rows = [
        jnp.stack([a_[i][0] * b_[0][j] + a_[i][1] * b_[1][j] + a_[i][2] * b_[2][j]
                   for j in range(3)], -1)
        for i in range(3)
    ]
    return jnp.stack(rows, -2)


def matvec(a: jnp.ndarray, v: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` the product of a 3x3 matrix and a vector."""
    return jnp.stack([dot(a[..., i, :], v) for i in range(3)], -1)
