"""The elastic metrics from Python: the same numbers as the Rust API's entry points, the
documented errors, and the GIL released (other threads run meanwhile)."""

import threading
import time

import numpy as np
import pytest

import sphereshape as ss


def shapes(level=2, k=4, seed=0):
    V, F = ss.icosphere(level)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(k):
        a = rng.normal(size=4) * 0.2
        s = 1 + a[0] * np.sin(3 * V[:, 0] + a[1]) * np.cos(2 * V[:, 1]) + a[2] * V[:, 2] ** 2
        out.append(np.ascontiguousarray(V * s[:, None] * np.array([1 + a[3], 1.0, 1.0])))
    return out, F


def test_srnf_matrix_matches_the_pairs_and_is_symmetric():
    xs, F = shapes()
    D = ss.distance_matrix(xs, metric="srnf", faces=F, group="so3", reparametrize=False)
    assert np.all(np.diag(D) == 0) and np.array_equal(D, D.T)
    for i in range(len(xs)):
        for j in range(i + 1, len(xs)):
            assert abs(D[i, j] - ss.srnf_distance(xs[i], xs[j], F)) < 1e-9
    q = ss.srnf(xs[0], F)
    assert q.shape == (len(F), 3)


def test_h2_geodesic_energy_distance_and_the_path_energy_agree():
    xs, F = shapes()
    path, st = ss.h2_geodesic(xs[0], xs[1], F, frames=5)
    assert path.shape == (5, len(xs[0]), 3)
    assert st["converged"] and st["energy"] < st["linear_energy"]
    assert abs(ss.path_energy(path, F) - st["energy"]) <= 1e-12 * st["energy"]
    assert abs(st["distance"] ** 2 - st["energy"]) <= 1e-12 * st["energy"]
    # At the minimum the gradient over the interior shapes is small against the endpoints'.
    e, g = ss.path_energy_gradient(path, F)
    assert g.shape == path.shape and abs(e - st["energy"]) <= 1e-12 * e
    assert np.linalg.norm(g[1:-1]) < 1e-2 * np.linalg.norm(g[[0, -1]])
    same = ss.geodesic(xs[0], xs[1], metric="h2", faces=F, frames=5)
    assert np.array_equal(same, path)
    # The matrix solves every pair with the default 9 shapes.
    D = ss.distance_matrix(xs[:3], metric="h2", faces=F)
    d9 = ss.h2_geodesic(xs[0], xs[1], F)[1]["distance"]
    assert D[0, 1] == d9 and D[1, 0] == d9


def test_h2_mean_and_coefficients_as_numbers():
    xs, F = shapes(k=3)
    m, st = ss.mean(xs, metric="h2", faces=F, frames=3)
    assert m.shape == xs[0].shape and len(st["distances"]) == 3 and st["converged"]
    by_name = ss.h2_norm2(xs[0], xs[1] - xs[0], F, "first-order")
    by_numbers = ss.h2_norm2(xs[0], xs[1] - xs[0], F, (1, 1, 1, 0.1, 0, 0))
    assert by_name == by_numbers


def test_h2_options_take_the_library_forms_and_defaults():
    """The keywords go through the library's GeodesicOptions: the coefficients as a preset's
    name, six numbers or a dict of some of the six names (the others from the default
    ``stretch``) give the same solve; bad values are the library's errors; ``defaults()`` lists
    the same options once."""
    xs, F = shapes(level=1, k=2)
    run = lambda **kw: ss.h2_geodesic(xs[0], xs[1], F, frames=3, reparametrize=False, **kw)[1]
    a = run(coefficients="first-order")
    assert a["energy"] == run(coefficients=(1, 1, 1, 0.1, 0, 0))["energy"] == run(coefficients={"b1": 1.0})["energy"]
    assert a["energy"] != run()["energy"]
    with pytest.raises(ss.SphereshapeError, match="coefficients"):
        run(coefficients={"a0": 0.0})
    with pytest.raises(ss.SphereshapeError, match="frames"):
        ss.h2_geodesic(xs[0], xs[1], F, frames=1)
    d = ss.defaults()
    assert d["h2_geodesic"]["frames"] == 9 and d["h2_mean"]["geodesic"] == d["h2_geodesic"]
    assert d["h2_coefficients"] == d["h2_geodesic"]["coefficients"] and d["h2_mean"]["frechet"] is True


def test_errors_are_exceptions():
    xs, F = shapes(k=2)
    with pytest.raises(ss.SphereshapeError, match="faces"):
        ss.geodesic(xs[0], xs[1], metric="h2")
    with pytest.raises(ss.SphereshapeError, match="coefficients"):
        ss.h2_norm2(xs[0], xs[1], F, "no-such-preset")
    with pytest.raises(ss.SphereshapeError, match="Dask"):
        ss.study(["a"], "out", client=object(), metric="srnf")
    bad = xs[1].copy()
    bad[3] = np.nan
    with pytest.raises(ss.SphereshapeError, match="vertex 3"):
        ss.srnf_distance(xs[0], bad, F)
    with pytest.raises(ss.SphereshapeError, match="kind"):
        ss.distance_matrix(xs, metric="srnf", faces=F, kind="full")


def test_the_gil_is_released_during_a_geodesic():
    xs, F = shapes(level=3)
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    t0 = time.perf_counter()
    ss.h2_geodesic(xs[0], xs[1], F, frames=5)
    t1 = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    assert len(during) >= 0.2 * (t1 - t0) / 0.002, (len(during), t1 - t0)


def test_srnf_reparametrization_undoes_a_known_warp_and_feeds_the_matrix():
    """B is A's surface sampled through a smooth warp of the sphere: modulo reparametrization
    the two are far closer than as parametrized; the matrix holds the pair's search."""
    V, F = ss.icosphere(3)

    def f(P):
        r = 1 + 0.25 * np.sin(3 * P[:, 0]) * P[:, 1] + 0.2 * P[:, 2] ** 2
        return np.stack([1.6 * r * P[:, 0], r * P[:, 1], 0.8 * r * P[:, 2]], axis=1)

    t = 0.3 * np.stack([V[:, 1] * V[:, 2], -V[:, 0] * V[:, 2], np.zeros(len(V))], axis=1)
    W = V + t
    W /= np.linalg.norm(W, axis=1)[:, None]
    A, B = f(V), f(W)
    res, st = ss.srnf_reparametrize(A, B, F)
    assert res.shape == A.shape
    assert st["distance_before"] > 0.1
    assert st["distance"] < 0.25 * st["distance_before"], st["distance"]
    assert st["distortion"]["flips"] == 0 and st["steps"]
    assert abs(st["distance"] - ss.srnf_distance(A, res, F, group="o3")) < 1e-9
    D = ss.distance_matrix([A, B], metric="srnf", faces=F)
    assert D[0, 1] == st["distance"] and D[1, 0] == st["distance"]
    plain = ss.distance_matrix([A, B], metric="srnf", faces=F, reparametrize=False)
    assert abs(plain[0, 1] - st["distance_before"]) < 1e-9
    with pytest.raises(ss.SphereshapeError, match="icosphere K"):
        ss.srnf_reparametrize(A, B, np.roll(F, 1, axis=0))
