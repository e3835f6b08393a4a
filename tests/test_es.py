"""jaxcr.es (PGPE) on toy objectives."""

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxcr import es


def test_pgpe_recovers_the_optimum_of_a_noisy_quadratic():
    target = jnp.array([0.2, 0.7, 0.55, 0.35])
    schedule = optax.cosine_decay_schedule(0.05, 300, alpha=0.02)
    strategy = es.pgpe(16, sigma_init=0.2, optimizer=optax.adam(schedule))
    state = strategy.init(jnp.full(4, 0.5))
    key = jax.random.PRNGKey(0)

    @jax.jit
    def iterate(state, i):
        cands, eps = strategy.ask(state, jax.random.fold_in(key, i))
        noise = 1e-3 * jax.random.normal(jax.random.fold_in(key, 10**6 + i), (32,))
        return strategy.tell(state, eps, jnp.sum((cands - target) ** 2, -1) + noise)

    for i in range(300):
        state = iterate(state, i)
    np.testing.assert_allclose(state.mean, target, atol=0.02)
    assert np.all(np.exp(state.log_sigma) < 0.1)  # the search narrowed around it


def test_centered_ranks_are_monotone_and_centred():
    r = es.centered_ranks(jnp.array([3.0, -1.0, 10.0, 0.5]))
    np.testing.assert_allclose(r, [1 / 6, -0.5, 0.5, -1 / 6])
