"""The meta-gradient reaches theta, alpha and phi, is second order, and skips the physics."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from leafjax import dataset, leaf, meta_imitation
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
    adv = jax.jit(jax.vmap(lambda t: leaf.advantages(cfg, t)))(traj)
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
    scale = min(1.0, cfg.inner_grad_clip / float(gnorm))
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


def test_meta_lr_steps_down_from_its_iteration(setup):
    """meta_lr_drop_at = 3, meta_lr_drop = 0.1: the factor is 1 before iteration 3 and 0.1 from it on,
    where the updates are those of a run at a tenth of the rate (same optimiser state layout, so a
    run written without the step-down resumes with it)."""
    from leafjax.meta import meta_lr_factor

    cfg, family, learner, params, batch = setup
    drop = dataclasses.replace(cfg, meta_lr_drop_at=3, meta_lr_drop=0.1)
    assert meta_lr_factor(cfg, 5) is None
    np.testing.assert_allclose([meta_lr_factor(drop, i) for i in (0, 2, 3, 9)], [1.0, 1.0, 0.1, 0.1])
    dropping = Learner(drop, family)
    tenth = Learner(dataclasses.replace(cfg, meta_lr=0.1 * cfg.meta_lr), family)
    opt_state = learner.optimizer.init(params)
    assert jax.tree.structure(dropping.optimizer.init(params)) == jax.tree.structure(opt_state)
    updates = lambda lrn, *args: leaf.meta_updates(lrn, leaf.ppo_loss, *args)
    (dropped, _), _ = jax.jit(lambda *a: updates(dropping, *a))(params, opt_state, batch, jnp.int32(3))
    (slow, _), _ = jax.jit(lambda *a: updates(tenth, *a))(params, opt_state, batch)
    for a, b in zip(jax.tree.leaves(dropped), jax.tree.leaves(slow)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-8)
    assert max(float(jnp.abs(a - b).max()) for a, b in zip(jax.tree.leaves(dropped), jax.tree.leaves(params))) > 0
    with pytest.raises(ValueError, match="meta-lr-drop 0.0: must be in"):
        Learner(dataclasses.replace(drop, meta_lr_drop=0.0), family)


def test_target_kl_stops_the_meta_updates_at_the_first_start_past_it(setup):
    """With target_kl, the result is the plain run cut at the first params whose KL from the rollout
    policy exceeds the target (that update and the later ones not applied), with its optimiser
    state: in the middle, and never (a target no KL reaches, or past the last update's start,
    changes nothing).  A tenth of the meta learning rate, where this batch's KL grows update by update."""
    cfg, family, learner, params, batch = setup
    n = 3

    def run(**kw):
        lrn = Learner(dataclasses.replace(cfg, **{"n_meta": n, "meta_lr": 1e-3, **kw}), family)
        updates = jax.jit(lambda *a: leaf.meta_updates(lrn, leaf.ppo_loss, *a))
        state, (_, aux, _) = updates(params, lrn.optimizer.init(params), batch)
        return state, np.asarray(aux["approx_kl"]), np.asarray(aux["applied"])

    def close(a, b):
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
            np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-9)

    _, kl, applied = run(n_meta=n + 1)  # kl[i]: at the params of i updates, i = 0..n
    assert kl[0] < 1e-6 and applied.all() and np.all(np.diff(kl) > 0), kl  # 0 updates: the rollout policy
    state, _, kept = run(target_kl=float(0.5 * (kl[1] + kl[2])))  # the third update starts past it
    assert kept.tolist() == [True, True, False], kl
    close(state, run(n_meta=2)[0])
    full = run()[0]
    for target in (0.5 * (kl[n - 1] + kl[n]), 1e9):  # kl[n] is the result's, which no update starts from
        state, _, kept = run(target_kl=float(target))
        assert kept.all()
        close(state, full)
