"""The GP and V4 on NumPy points, reconstruction and scoring."""

import numpy as np
import pytest

import tidepool


def test_the_gp_posterior_at_a_training_point_with_tiny_noise_is_the_target():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 100, size=(25, 2))
    y = np.sin(x[:, 0] / 20) + np.cos(x[:, 1] / 30)
    gp = tidepool.GP.fit(x, y, hyper=(25.0, 1.0, 1e-10), optimize=False)
    mean, sd = gp.predict(x)
    np.testing.assert_allclose(mean, y, atol=1e-5)
    assert np.all(sd < 1e-3)
    assert gp.hyper == (25.0, 1.0, 1e-10) and gp.n_train == 25


def test_the_gp_fit_maximises_the_likelihood_from_the_papers_start():
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 200, size=(60, 2))
    y = np.sin(x[:, 0] / 40) * 5 + rng.normal(0, 0.1, 60)
    fixed = tidepool.GP.fit(x, y, optimize=False)
    fitted = tidepool.GP.fit(x, y)
    assert fitted.lml > fixed.lml
    assert fitted.report["evaluations"] > 0
    mean, sd = fitted.predict(np.array([[100.0, 100.0]]))
    assert mean.shape == (1,) and sd.shape == (1,)


def test_gp_inputs_are_checked_by_name():
    with pytest.raises(tidepool.InvalidInputError, match="x"):
        tidepool.GP.fit(np.ones(4), np.ones(4))
    with pytest.raises(tidepool.InvalidInputError, match="y"):
        tidepool.GP.fit(np.ones((4, 2)), np.ones(3))
    with pytest.raises(tidepool.InvalidInputError, match="config"):
        tidepool.GP.fit(np.ones((4, 2)), np.ones(4), config="nope")


def test_v4_reproduces_its_data_points():
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 10, size=(30, 2))
    v = rng.uniform(0, 20, size=30)
    s = tidepool.V4(p, v)
    np.testing.assert_allclose(s.evaluate(p), v, atol=1e-8)
    assert s.merged_points == 30 and s.weights.shape == (30,)


def test_reconstruction_and_scores_of_a_run(scenarios):
    truth = scenarios[0].field
    run = tidepool.simulate("lawnmower", truth, seed=1)
    gp = tidepool.reconstruct(run, truth, method="gp", with_variance=True)
    v4 = tidepool.reconstruct(run, truth, method="v4", coords="deg")
    assert gp.field.shape == (21, 41) and gp.var.shape == (21, 41) and gp.fit is not None
    assert v4.var is None and v4.coords == "deg"
    e = tidepool.rmse(v4.field, truth)
    # The paper's unit is sqrt(SSE) / N = rmse / sqrt(N).
    assert tidepool.paper_unit(v4.field, truth) == pytest.approx(e / np.sqrt(861))
    assert tidepool.rmse(truth, truth) == 0.0
    # The estimate at sampled cells is the sample (V4 interpolates).
    c = run.sample_cells
    np.testing.assert_allclose(v4.field.values[c[:, 1], c[:, 0]], run.sample_values, atol=1e-6)
    assert tidepool.checkpoints_for(190)[-1] == 190
    with pytest.raises(tidepool.InvalidInputError, match="method"):
        tidepool.reconstruct(run, truth, method="kriging")


def test_the_gp_with_fixed_hyperparameters_is_scikit_learns():
    sklearn = __import__("pytest").importorskip("sklearn.gaussian_process")
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    rng = np.random.default_rng(4)
    x = rng.uniform(0, 100, size=(40, 2))
    y = np.sin(x[:, 0] / 15) * 3 + rng.normal(0, 0.2, 40)
    ell, sf2, sn2 = 30.0, 4.0, 0.05
    ours = tidepool.GP.fit(x, y, hyper=(ell, sf2, sn2), optimize=False)
    kernel = ConstantKernel(sf2, "fixed") * RBF(ell, "fixed") + WhiteKernel(sn2, "fixed")
    ref = sklearn.GaussianProcessRegressor(kernel, optimizer=None, alpha=0.0).fit(x, y)
    q = rng.uniform(0, 100, size=(25, 2))
    mean, sd = ours.predict(q)
    m_ref, sd_ref = ref.predict(q, return_std=True)
    np.testing.assert_allclose(mean, m_ref, rtol=0, atol=1e-8)
    # scikit-learn's std includes the WhiteKernel's noise at new points; ours is latent.
    np.testing.assert_allclose(sd, np.sqrt(np.maximum(sd_ref**2 - sn2, 0)), rtol=0, atol=1e-7)
