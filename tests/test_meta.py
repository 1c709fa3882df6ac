"""The meta-gradient reaches theta, alpha and phi, is second order, and skips the physics."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from leafjax import dataset, leaf, meta_imitation
from leafjax.adapt import INNER_GRAD_CLIP
from leafjax.dataset import dataset_path
from leafjax.meta import Learner
from leafjax.rollout import rollout
from leafjax.types import MetaBatch
from tasks import make


def norms(tree):
    return {k: float(jnp.sqrt(sum(jnp.sum(x**2) for x in jax.tree.leaves(v)))) for k, v in tree.items()}


@pytest.fixture(scope="module")
def fold0(tiny_cfg):
    """Fold 0 (10 tasks) of the tiny preset's dataset (recorded once for the test run, conftest)."""
    family = make(tiny_cfg.data.family)
    return dataset.load_fold(dataset_path(tiny_cfg, family), 0, family)


@pytest.fixture(scope="module")
def setup(tiny_cfg, fold0):
    cfg = dataclasses.replace(tiny_cfg, method="leaf-metric")
    family = make(cfg.data.family)
    learner = Learner(cfg, family)
    params = learner.init_params(jax.random.PRNGKey(0))
    # a nonzero metric-net output layer, so phi's gradient is not trivially structured
    params = params.replace(phi=jax.tree.map(lambda x: x + 0.05, params.phi))
    idx = jnp.arange(2)
    task = jax.tree.map(lambda x: x[idx], fold0.task)
    dem = jax.tree.map(lambda x: x[idx], fold0.demos)
    # jitted: one compile each, where running them op by op compiles every MJX operation apart
    thetas = jax.jit(jax.vmap(learner.adapt, (None, 0, None)), static_argnums=2)(params, dem, cfg.inner_steps)
    roll = lambda th, t, k: rollout(family, learner.policy_mean, th, t, k, 3)
    traj = jax.jit(jax.vmap(roll))(thetas, task, jax.random.split(jax.random.PRNGKey(1), 2))
    adv = jax.jit(jax.vmap(leaf.advantages))(traj)
    batch = MetaBatch(demos=dem, obs=traj.obs, actions=traj.actions, logp_old=traj.logp, advantages=adv,
                      perfect=jax.tree.map(lambda x: x[idx], fold0.perfect))
    return cfg, family, learner, params, batch


def meta_grad(learner, params, batch, outer_loss=leaf.ppo_loss):
    return jax.jit(jax.grad(lambda p, b: outer_loss(learner, p, b)[0]))(params, batch)


def test_meta_gradient_reaches_theta_alpha_phi(setup):
    _, _, learner, params, batch = setup
    g = meta_grad(learner, params, batch)
    n = norms({"theta": g.theta, "alpha": g.alpha, "phi": g.phi})
    assert all(np.isfinite(v) and v > 1e-8 for v in n.values()), n


def test_meta_gradient_is_second_order(setup):
    cfg, family, learner, params, batch = setup
    first = Learner(dataclasses.replace(cfg, first_order=True), family)
    g2, g1 = meta_grad(learner, params, batch), meta_grad(first, params, batch)
    diff = norms({"theta": jax.tree.map(jnp.subtract, g2.theta, g1.theta)})["theta"]
    assert diff > 1e-3 * norms({"theta": g2.theta})["theta"]
    # first-order MAML gives phi no gradient at all: it enters only through the inner gradient
    assert norms({"phi": g1.phi})["phi"] == 0.0
    assert norms({"phi": g2.phi})["phi"] > 0.0


def test_no_gradient_flows_through_the_physics(setup):
    _, family, learner, params, batch = setup
    task = family.sample_task(jax.random.PRNGKey(5))

    def final_distance(theta):
        traj = rollout(family, learner.policy_mean, theta, task, jax.random.PRNGKey(0), 2)
        return traj.rewards.sum() + traj.obs.sum()

    g = jax.jit(jax.grad(final_distance))(params.theta)
    assert all(float(jnp.abs(x).max()) == 0.0 for x in jax.tree.leaves(g))


def test_zero_inner_steps_is_theta(setup):
    cfg, _, learner, params, batch = setup
    demos0 = jax.tree.map(lambda x: x[0], batch.demos)
    theta = learner.adapt(params, demos0, 0)
    for a, b in zip(jax.tree.leaves(theta), jax.tree.leaves(params.theta)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="inner steps"):
        learner.adapt(params, demos0, cfg.inner_steps + 1)


def test_one_inner_step_is_sgd_with_alpha(setup):
    """theta' = theta - alpha_0 * clip(grad L(theta, demo_0)), by direct computation."""
    cfg, _, learner, params, batch = setup
    demos0 = jax.tree.map(lambda x: x[0], batch.demos)
    demo = jax.tree.map(lambda x: x[0], demos0)
    grad = jax.grad(lambda th: learner.loss.value(params.phi, demo, learner.policy_mean(th, demo.obs)))(params.theta)
    gnorm = jnp.sqrt(sum(jnp.sum(x**2) for x in jax.tree.leaves(grad)))
    scale = min(1.0, INNER_GRAD_CLIP / float(gnorm))
    expected = jax.tree.map(lambda p, a, g: p - a[0] * g * scale, params.theta, params.alpha, grad)
    got = learner.adapt(params, demos0, 1)
    for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(expected)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7)


@pytest.fixture(scope="module")
def tiny_step(tiny_cfg, fold0):
    """The tiny preset's learner, its train step on fold 0, and that step jitted as the trainer jits
    it (state donated): one trace and compile for the two tests that run it."""
    family = make(tiny_cfg.data.family)
    step = leaf.make_train_step(tiny_cfg, family)
    on_fold0 = lambda state, key: step(state, key, fold0)
    return Learner(tiny_cfg, family), on_fold0, jax.jit(step, donate_argnums=0)


def test_train_step_vmaps_over_a_seed_axis(tiny_step, fold0):
    """Several seeds in one call: vmap(train_step) over stacked states equals one run per seed."""
    learner, step, one_step = tiny_step
    states = [learner.init_state(s) for s in (0, 1)]
    keys = jnp.stack([jax.random.fold_in(s.key, 0) for s in states])
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *states)
    both, metrics = jax.jit(jax.vmap(step))(stacked, keys)
    for i, s in enumerate(states):
        one, m = one_step(s, keys[i], fold0)
        np.testing.assert_allclose(metrics["loss_last"][i], m["loss_last"], rtol=1e-4, atol=1e-6)
        for a, b in zip(jax.tree.leaves(one.params), jax.tree.leaves(both.params)):
            np.testing.assert_allclose(a, b[i], rtol=1e-4, atol=1e-6)


def test_train_step_compiles_once(tiny_step, fold0):
    """No retrace after the first iteration (a weak-typed leaf in the initial state once caused one)."""
    learner, _, step = tiny_step
    state = learner.init_state(0)
    for it in range(3):
        state, _ = step(state, jax.random.fold_in(state.key, it), fold0)
    assert step._cache_size() == 1


def test_meta_imitation_gradient_reaches_the_linear_loss(setup):
    """DAML's outer BC objective on the held-out perfect demo trains theta, alpha and phi."""
    cfg, family, _, _, batch = setup
    learner = Learner(dataclasses.replace(cfg, method="meta-imitation"), family)
    params = learner.init_params(jax.random.PRNGKey(2))
    loss, _ = meta_imitation.imitation_loss(learner, params, batch)
    g = meta_grad(learner, params, batch, meta_imitation.imitation_loss)
    n = norms({"theta": g.theta, "alpha": g.alpha, "phi": g.phi})
    assert np.isfinite(float(loss)) and all(v > 1e-8 for v in n.values()), n


def test_meta_imitation_learns_the_same_with_any_env_count(tiny_cfg, fold0):
    """Meta-imitation's outer objective uses no rollout, so it steps one episode per task (for the
    success log) whatever ``envs_per_task`` says, and its parameters do not depend on it."""
    family = make(tiny_cfg.data.family)
    params = []
    for envs in (2, 6):
        cfg = dataclasses.replace(tiny_cfg, method="meta-imitation", envs_per_task=envs)
        state = Learner(cfg, family).init_state(0)
        step = jax.jit(meta_imitation.make_train_step(cfg, family))
        state, _ = step(state, jax.random.fold_in(state.key, 0), fold0)
        params.append(state.params)
    for a, b in zip(*map(jax.tree.leaves, params)):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)


def test_log_std_is_clipped_and_stops_there():
    """The policy's log-std is clipped to LOG_STD_BOUNDS; beyond a bound the entropy bonus has no gradient."""
    from leafjax import networks

    lo, hi = networks.LOG_STD_BOUNDS
    theta = {"log_std": jnp.array([hi + 2.0, 0.5 * (lo + hi), lo - 1.0])}
    np.testing.assert_allclose(networks.log_std(theta), [hi, 0.5 * (lo + hi), lo])
    grad = jax.grad(lambda th: networks.gaussian_entropy(networks.log_std(th)))(theta)["log_std"]
    np.testing.assert_allclose(grad, [0.0, 1.0, 0.0])


def test_meta_lr_decays_on_a_cosine_to_its_final_fraction(tiny_cfg):
    """meta_lr_final < 1 decays the rate over iterations x n_meta updates: the first update gets
    meta_lr, the middle one (1 + final) / 2 of it, the last final x meta_lr; 1.0 keeps a float."""
    from leafjax.meta import meta_lr_schedule

    cfg = dataclasses.replace(tiny_cfg, meta_lr=0.01, meta_lr_final=0.1, iterations=10, n_meta=5)
    schedule = meta_lr_schedule(cfg)
    np.testing.assert_allclose([schedule(0), schedule(25), schedule(50), schedule(80)],
                               [0.01, 0.0055, 0.001, 0.001], rtol=1e-6)
    assert meta_lr_schedule(dataclasses.replace(cfg, meta_lr_final=1.0)) == 0.01
    with pytest.raises(ValueError, match="meta-lr-final 1.5: must be in"):
        meta_lr_schedule(dataclasses.replace(cfg, meta_lr_final=1.5))


def test_meta_lr_scales_step_the_rate_down_from_their_iterations(tiny_cfg):
    """meta_lr_scales ((3, 0.1), (6, 0.5)) with n_meta 5: the rate is meta_lr up to update 14, a tenth
    from update 15 (iteration 3's first), a twentieth from update 30; over a cosine, it scales the cosine."""
    from leafjax.meta import meta_lr_schedule

    cfg = dataclasses.replace(tiny_cfg, meta_lr=0.01, iterations=10, n_meta=5, meta_lr_scales=((3, 0.1), (6, 0.5)))
    schedule = meta_lr_schedule(cfg)
    np.testing.assert_allclose([schedule(c) for c in (0, 14, 15, 29, 30, 49)],
                               [0.01, 0.01, 0.001, 0.001, 0.0005, 0.0005], rtol=1e-6)
    cosine = meta_lr_schedule(dataclasses.replace(cfg, meta_lr_final=0.1))
    plain = meta_lr_schedule(dataclasses.replace(cfg, meta_lr_final=0.1, meta_lr_scales=()))
    np.testing.assert_allclose([cosine(c) for c in (14, 15, 25, 30)],
                               [plain(14), 0.1 * plain(15), 0.1 * plain(25), 0.05 * plain(30)], rtol=1e-6)
    for bad in (((3, 0.0),), ((0, 0.1),), ((3, 1.5),), ((6, 0.1), (3, 0.1)), ((3, 0.1), (3, 0.5))):
        with pytest.raises(ValueError, match="meta-lr-scales"):
            meta_lr_schedule(dataclasses.replace(cfg, meta_lr_scales=bad))


def test_a_scaled_rate_updates_as_a_run_at_that_rate(setup):
    """Once the optimiser has taken 3 x n_meta updates, meta_lr_scales ((3, 0.1),) gives the updates of
    a run at a tenth of the rate (the schedule's own count alone set forward, Adam's moments fresh)."""
    cfg, family, learner, params, batch = setup
    dropping = Learner(dataclasses.replace(cfg, meta_lr_scales=((3, 0.1),)), family)
    tenth = Learner(dataclasses.replace(cfg, meta_lr=0.1 * cfg.meta_lr), family)
    is_count = lambda s: isinstance(s, optax.ScaleByScheduleState)
    at = lambda state, n: jax.tree.map(lambda s: s._replace(count=jnp.int32(n)) if is_count(s) else s, state,
                                       is_leaf=is_count)
    updates = lambda lrn: jax.jit(lambda *a: leaf.meta_updates(lrn, leaf.ppo_loss, *a))
    opt_state = dropping.optimizer.init(params)
    assert any(is_count(s) for s in jax.tree.leaves(opt_state, is_leaf=is_count))
    (dropped, _), _ = updates(dropping)(params, at(opt_state, 3 * cfg.n_meta), batch)
    (slow, _), _ = updates(tenth)(params, tenth.optimizer.init(params), batch)
    for a, b in zip(jax.tree.leaves(dropped), jax.tree.leaves(slow)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-8)
    (early, _), _ = updates(dropping)(params, opt_state, batch)
    (full, _), _ = updates(learner)(params, learner.optimizer.init(params), batch)
    for a, b in zip(jax.tree.leaves(early), jax.tree.leaves(full)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-8)
