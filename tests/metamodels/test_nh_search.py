"""The paper's Nh search ("Selecting network architecture"): stop rule, optimum, retrains."""

import warnings

import numpy as np
import pytest
import torch

from vehicle_assets.metamodels.nh_search import nh_search, quadratic_optimum
from vehicle_assets.metamodels.trainers import (
    SlopeTargets,
    TrainingDataError,
    TrainingDataWarning,
)


def test_quadratic_optimum_recovers_vertex_of_synthetic_curve():
    """Three points of e(h) = 0.002 (h - 17.3)^2 + 0.05 give the vertex 17.3, rounded to 17."""
    h = np.array([5.0, 10.0, 15.0, 20.0])
    e = 0.002 * (h - 17.3) ** 2 + 0.05
    e[0] = 1.0
    nh, info = quadratic_optimum(h, e)
    assert nh == 17
    assert info["vertex"] == pytest.approx(17.3, abs=1e-9)
    assert info["points_hidden"] == [10.0, 15.0, 20.0]


def test_quadratic_optimum_clipped_and_nonconvex():
    """A vertex outside the searched range is clipped to it; a concave fit falls back to the
    smallest of the three points."""
    h = [10, 15, 20]
    nh, info = quadratic_optimum(h, [0.5, 0.3, 0.2 + 1e-3], bounds=(10, 20))
    assert info["vertex"] > 20 and nh == 20
    nh, info = quadratic_optimum(h, [0.3, 0.2, 0.4 - 0.35])
    assert info["method"].startswith("not convex") and nh == 20
    nh, _ = quadratic_optimum([5, 10], [0.2, 0.3])
    assert nh == 5


def _g(x):
    """The paper's Fig. 6 function g(x) = (x - 2)(2x + 1) / (1 + x^2)."""
    return (x - 2) * (2 * x + 1) / (1 + x**2)


def _data(seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-6, 12, (400, 1))
    xv = rng.uniform(-6, 12, (150, 1))
    return x, _g(x[:, 0]) + 0.02 * rng.normal(size=400), xv, _g(xv[:, 0])


def test_search_follows_the_paper_rule():
    """Nh grows at a fixed step until the mean validation MAE (over Na repeats) stops decreasing;
    the optimum is the quadratic's over the last three points; it is retrained `retrains` times,
    the best by validation MAE kept and all kept as the ensemble."""
    x, y, xv, yv = _data()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        r = nh_search(
            x,
            y,
            xv,
            yv,
            nh_start=1,
            nh_step=3,
            nh_max=40,
            repeats=2,
            epochs=150,
            retrains=3,
            seed=4,
        )
    curve = r.curve[r.curve["before_stop"]]
    means = curve["val_mae_mean"].to_numpy()
    assert np.all(np.diff(means)[:-1] < 0)
    assert means[-1] >= means[-2] or curve.index[-1] == 40
    expected, _ = quadratic_optimum(
        curve.index.to_numpy(), means, (curve.index[0], curve.index[-1])
    )
    assert r.optimum_hidden == expected
    assert len(r.ensemble) == 3 and all(n.hidden == r.optimum_hidden for n in r.ensemble)
    val = [n.info["validation"]["mae"] for n in r.ensemble]
    assert r.best is r.ensemble[int(np.argmin(val))]
    search = r.records[r.records["phase"] == "search"]
    assert len(search) == 2 * len(r.curve)
    np.testing.assert_allclose(
        search.groupby("hidden")["val_mae"].mean().to_numpy(), r.curve["val_mae_mean"].to_numpy()
    )
    assert set(r.histories) == set(
        zip(r.records["phase"], r.records["hidden"], r.records["repeat"], strict=True)
    )
    assert all(len(h) == 151 for h in r.histories.values())
    assert r.best.info["validation"]["mae"] < 0.05 * np.ptp(yv)


def test_search_results_do_not_depend_on_block():
    """Seeds come from (seed, Nh, repeat), so batching two Nh values per run changes nothing but
    rounding."""
    x, y, xv, yv = _data(1)
    kw = dict(
        nh_start=2,
        nh_step=2,
        nh_max=6,
        repeats=2,
        epochs=4,
        retrains=2,
        seed=0,
        dtype=torch.float64,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        a = nh_search(x, y, xv, yv, block=1, **kw)
        b = nh_search(x, y, xv, yv, block=3, **kw)
    shared = a.curve.index.intersection(b.curve.index)
    np.testing.assert_allclose(
        a.curve.loc[shared, "val_mae_mean"], b.curve.loc[shared, "val_mae_mean"], rtol=1e-8
    )


def _weights(network):
    return np.concatenate([np.ravel(network.W1), network.b1, np.ravel(network.W2), [network.b2]])


@pytest.mark.parametrize("block", [1, 2])
def test_reused_search_networks_are_the_first_retrains_and_the_rest_are_unchanged(block):
    """With reuse_search, where the search trains as a retrain would (one precision), the search's
    networks at the optimum Nh are the ensemble's first members, weight for weight, and the other
    members are the networks a search without reuse retrains at the same indices (their seeds
    depend on the index only; float64, where a batch of one and a batch of three agree to
    rounding); the records say which were reused, at no retrain time."""
    x, y, xv, yv = _data(2)
    kw = dict(
        nh_start=2,
        nh_step=2,
        nh_max=4,
        repeats=2,
        epochs=30,
        retrains=3,
        seed=5,
        block=block,
        algorithm="lm",
        dtype=torch.float64,
        retrain_dtype=torch.float64,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        plain = nh_search(x, y, xv, yv, **kw)
        reused = nh_search(x, y, xv, yv, reuse_search=True, **kw)
    h = reused.optimum_hidden
    assert h == plain.optimum_hidden and h in (2, 4)
    searched = reused.records[(reused.records["phase"] == "search") & (reused.records.hidden == h)]
    retrained = reused.records[reused.records["phase"] == "retrain"]
    assert retrained["reused"].tolist() == [True, True, False]
    assert retrained["wall_time_s"].iloc[:2].tolist() == [0.0, 0.0]
    np.testing.assert_array_equal(retrained["val_mae"].iloc[:2], searched["val_mae"])
    assert len(reused.ensemble) == 3
    for member in reused.ensemble[:2]:
        assert member.info["reused_from_search"] is True
    np.testing.assert_allclose(
        _weights(reused.ensemble[2]), _weights(plain.ensemble[2]), rtol=1e-9, atol=1e-9
    )
    assert not np.array_equal(_weights(reused.ensemble[0]), _weights(plain.ensemble[0]))
    np.testing.assert_array_equal(
        reused.histories[("retrain", h, 1)], reused.histories[("search", h, 1)]
    )
    assert reused.options["reuse_search"] is True
    val = [n.info["validation"]["mae"] for n in reused.ensemble]
    assert reused.best is reused.ensemble[int(np.argmin(val))]


def _dg(x):
    """g's slope, dg/dx, of _g."""
    return ((4 * x - 3) * (1 + x**2) - 2 * x * (x - 2) * (2 * x + 1)) / (1 + x**2) ** 2


@pytest.mark.parametrize("otherwise", ["precision", "slopes"])
def test_reuse_changes_nothing_where_the_search_trains_otherwise(otherwise):
    """Retrains in another precision than the search's, or learning slopes that the search did
    not (slopes_in_search=False): reuse_search trains every retrain, and the result is the search
    without it."""
    x, y, xv, yv = _data(3)
    kw = dict(nh_start=2, nh_step=2, nh_max=4, repeats=1, epochs=20, retrains=2, seed=1)
    if otherwise == "slopes":
        kw |= dict(
            dtype=torch.float64,
            retrain_dtype=torch.float64,
            algorithm="lm",
            slopes=SlopeTargets((0,), _dg(x), 0.1),
            slopes_in_search=False,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        plain = nh_search(x, y, xv, yv, **kw)
        reused = nh_search(x, y, xv, yv, reuse_search=True, **kw)
    assert not reused.records["reused"].any()
    for a, b in zip(plain.ensemble, reused.ensemble, strict=True):
        np.testing.assert_array_equal(_weights(a), _weights(b))


def test_search_rejects_bad_validation_and_too_small_training_set():
    """Bad input is named: NaN validation rows, and a training set smaller than the weights of
    the smallest network."""
    x, y, xv, yv = _data()
    xv = xv.copy()
    xv[3, 0] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        with pytest.raises(TrainingDataError, match=r"1 validation rows .*\[3\]"):
            nh_search(x, y, xv, yv, epochs=2)
        with pytest.raises(TrainingDataError, match="m < d"):
            nh_search(x[:20], y[:20], xv, yv, nh_start=10, epochs=2)


def test_package_name_calls_the_search_after_submodule_import():
    """INTERFACES: metamodels.nh_search(...) is the search, even once the submodule of the same
    name has been imported (which binds the module on the package)."""
    import vehicle_assets.metamodels as metamodels
    import vehicle_assets.metamodels.nh_search as module

    assert callable(metamodels.nh_search) and callable(module)
    x, y, xv, yv = _data(2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        r = metamodels.nh_search(
            x, y, xv, yv, nh_start=2, nh_max=4, nh_step=2, repeats=1, epochs=3, retrains=1
        )
    assert r.optimum_hidden in (2, 4) and len(r.ensemble) == 1
