"""Kendall shape space from Python, cross-checked against scipy's Procrustes and numpy written
from the formulas."""

import numpy as np
import pytest

import sphereshape as ss


def preshape(x):
    x = x - x.mean(0)
    return x / np.linalg.norm(x)


def random_rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.fixture()
def clouds():
    rng = np.random.default_rng(7)
    base = rng.normal(size=(200, 3))
    return [base + 0.05 * rng.normal(size=base.shape) for _ in range(5)]


def test_distance_matches_scipy_procrustes(clouds):
    from scipy.spatial import procrustes

    x, y = clouds[0], clouds[1]
    rho = ss.distance(x, y)
    _, _, disparity = procrustes(x, y)  # allows reflections: O(3); disparity = sin² ρ
    assert np.sin(rho) ** 2 == pytest.approx(disparity, rel=1e-12)
    assert ss.distance(x, y, kind="full") == pytest.approx(np.sin(rho), rel=1e-14)
    assert ss.distance(x, y, kind="partial") == pytest.approx(2 * np.sin(rho / 2), rel=1e-14)


def test_distance_is_invariant_and_symmetric(clouds):
    rng = np.random.default_rng(3)
    x, y = clouds[0], clouds[2]
    moved = 3.7 * x @ random_rotation(rng).T + np.array([1.0, -2.0, 5.0])
    assert ss.distance(x, moved) < 1e-7
    assert ss.distance(x, y) == pytest.approx(ss.distance(y, x), rel=1e-13)
    mirror = x * np.array([-1.0, 1.0, 1.0])
    assert ss.distance(x, mirror, group="o3") < 1e-7
    assert ss.distance(x, mirror, group="so3") > 0.1
    m = ss.distance_matrix(clouds)
    assert m.shape == (5, 5)
    np.testing.assert_array_equal(m, m.T)
    np.testing.assert_array_equal(np.diag(m), 0.0)
    # The matrix works on pre-shapes computed once; the pair function from the raw clouds.
    assert m[0, 1] == pytest.approx(ss.distance(clouds[0], clouds[1]), rel=1e-13)


def test_mean_is_a_critical_point_and_geodesic_endpoints(clouds):
    mu, st = ss.mean(clouds)
    assert st["gradient_norm"] <= 1e-12
    assert np.linalg.norm(mu.mean(0)) < 1e-14 and np.linalg.norm(mu) == pytest.approx(1.0, abs=1e-14)
    # The Karcher mean minimizes Σρ²: no shape moves it by more than a perturbation does.
    f = sum(ss.distance(mu, c) ** 2 for c in clouds)
    g = sum(ss.distance(mu + 1e-3 * clouds[0] / np.linalg.norm(clouds[0]), c) ** 2 for c in clouds)
    assert f <= g
    x, y = clouds[0], clouds[1]
    frames = ss.geodesic(x, y, [0.0, 0.5, 1.0])
    assert frames.shape == (3, 200, 3)
    np.testing.assert_allclose(frames[0], preshape(x), atol=1e-14)
    assert ss.distance(frames[2], y) < 1e-7
    assert ss.distance(x, frames[1]) == pytest.approx(0.5 * ss.distance(x, y), rel=1e-9)
    one = ss.geodesic(x, y, 0.25)
    assert one.shape == (200, 3)


def test_pca_modes_are_orthonormal_tangents(clouds):
    p = ss.pca(clouds)
    k = p["modes"].shape[0]
    assert k >= 1 and p["mean"].shape == (200, 3)
    e = p["modes"].reshape(k, -1)
    np.testing.assert_allclose(e @ e.T, np.eye(k), atol=1e-10)
    np.testing.assert_allclose(e @ p["mean"].reshape(-1), 0.0, atol=1e-10)
    assert sum(p["explained"]) == pytest.approx(1.0, rel=1e-12)


def test_errors(clouds):
    with pytest.raises(ss.SphereshapeError, match="points"):
        ss.distance(clouds[0], clouds[1][:10])
    with pytest.raises(ss.SphereshapeError, match="group"):
        ss.distance(clouds[0], clouds[1], group="o4")
    with pytest.raises(ss.SphereshapeError, match="degenerate"):
        ss.distance(np.ones((5, 3)), clouds[0][:5])


def test_distance_block_equals_the_matrix_bitwise(clouds):
    d = ss.distance_matrix(clouds)
    np.testing.assert_array_equal(ss.distance_block(clouds[:2], 0, clouds[2:], 2), d[:2, 2:])
    np.testing.assert_array_equal(ss.distance_block(clouds[3:], 3, clouds, 0, group="o3"), d[3:, :])
    assert ss.distance_block([c.tolist() for c in clouds[:1]], 0, clouds[1:2], 1).shape == (1, 1)
    with pytest.raises(ss.SphereshapeError):
        ss.distance_block(clouds[:1], -1, clouds[1:], 1)
    with pytest.raises(ss.SphereshapeError):
        ss.distance_block(clouds[:1], 0, [np.zeros((200, 2))], 1)
