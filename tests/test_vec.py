"""``jaxcr.vec`` against its docstrings: every product and sum as written, added left to
right, bit for bit (numpy's elementwise float64 arithmetic as the reference), and each
entry independent of the batch it is computed in."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from jaxcr import vec

SETTINGS = settings(max_examples=25, deadline=None)
# 0 or 1e-100 <= |x| <= 1e3: no product or sum is subnormal (XLA:CPU flushes those to 0)
magnitude = st.floats(1e-100, 1e3, allow_nan=False, allow_infinity=False, width=64)
finite = st.one_of(st.just(0.0), magnitude, magnitude.map(lambda x: -x))
batch = st.integers(1, 6)


def _stack(shape):
    return batch.flatmap(lambda n: hnp.arrays(np.float64, (n,) + shape, elements=finite))


def _reference_matmul(a, b):
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i in range(3):
        for j in range(3):
            out[..., i, j] = a[..., i, 0] * b[..., 0, j] + a[..., i, 1] * b[..., 1, j] \
                + a[..., i, 2] * b[..., 2, j]
    return out


matmul, matvec = jax.jit(vec.matmul), jax.jit(vec.matvec)
dot, cross, total = jax.jit(vec.dot), jax.jit(vec.cross), jax.jit(vec.total)


@SETTINGS
@given(ab=_stack((2, 3, 3)))
def test_matmul_is_the_entrywise_sum_left_to_right(ab):
    a, b = ab[:, 0], ab[:, 1]
    np.testing.assert_array_equal(np.asarray(matmul(a, b)), _reference_matmul(a, b))
    np.testing.assert_allclose(np.asarray(matmul(a, b)), a @ b, rtol=1e-12, atol=1e-9)


@SETTINGS
@given(a=_stack((3, 3)), v=hnp.arrays(np.float64, (3,), elements=finite))
def test_matvec_is_dot_per_row(a, v):
    want = np.stack([a[:, i, 0] * v[0] + a[:, i, 1] * v[1] + a[:, i, 2] * v[2]
                     for i in range(3)], -1)
    np.testing.assert_array_equal(np.asarray(matvec(a, jnp.asarray(v))), want)
    np.testing.assert_array_equal(np.asarray(matvec(a, jnp.asarray(v))),
                                  np.asarray(dot(a, jnp.broadcast_to(v, a.shape))))


@SETTINGS
@given(ab=_stack((2, 5)))
def test_dot_cross_total_as_written(ab):
    a, b = ab[:, 0], ab[:, 1]
    np.testing.assert_array_equal(np.asarray(total(a)), (((a[:, 0] + a[:, 1]) + a[:, 2])
                                                         + a[:, 3]) + a[:, 4])
    a3, b3 = a[:, :3], b[:, :3]
    np.testing.assert_array_equal(np.asarray(dot(a3, b3)),
                                  a3[:, 0] * b3[:, 0] + a3[:, 1] * b3[:, 1] + a3[:, 2] * b3[:, 2])
    np.testing.assert_allclose(np.asarray(cross(a3, b3)), np.cross(a3, b3), rtol=1e-12,
                               atol=1e-9)


def test_an_entry_does_not_depend_on_its_batch():
    """The same matrices alone and in a batch of 64 under vmap: the same bits."""
    key = jax.random.PRNGKey(3)
    a, b = jax.random.normal(key, (2, 64, 3, 3), jnp.float64)
    many = jax.jit(jax.vmap(vec.matmul))(a, b)
    one = jax.jit(vec.matmul)(a[17], b[17])
    np.testing.assert_array_equal(np.asarray(many[17]), np.asarray(one))
