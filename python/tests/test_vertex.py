"""The per-vertex tests and the covariate models through the Python module: a planted bump found
where it is, the results the same for the same seed and across thread counts, the errors of bad
input as SphereshapeError, the linear model and PERMANOVA of a design on small arrays."""

import os
import subprocess
import sys

import numpy as np
import pytest

import sphereshape as ss


def planted(level=2, n=6, amp=0.08, seed=0, noise=0.01):
    V, F = ss.icosphere(level)
    rng = np.random.default_rng(seed)
    ang = np.arccos(np.clip(V[:, 2], -1, 1))
    bump = np.where(ang < 0.7, 0.5 * (1 + np.cos(np.pi * ang / 0.7)), 0.0)
    clouds = []
    for i in range(2 * n):
        r = 1 + (amp * bump if i >= n else np.zeros_like(bump))
        # noise sd 0.01: the bump is 8 sd at its top and 5 sd at 0.28 rad (K level 2's first
        # ring), so the normal t there (about 8 with 6 + 6 members) clears the max-statistic
        # threshold (about 5.3 at 0.05 over 162 vertices).
        clouds.append(V * r[:, None] + noise * rng.standard_normal(V.shape))
    return V, F, clouds, ["a"] * n + ["b"] * n, ang


def test_a_bump_is_found_where_it_is():
    V, F, clouds, groups, ang = planted()
    r = ss.vertex_tests(clouds, F, groups, permutations=499, seed=1)
    assert r["hotelling"]["p_fwe"].shape == (len(V),)
    assert r["points"].shape == (12, len(V), 3)
    near, far = ang < 0.3, ang > 0.9
    assert (r["normal"]["p_fwe"][near] <= 0.05).all()
    assert (r["normal"]["p_fwe"][far] <= 0.05).mean() < 0.02
    assert (r["effect"][near] > 0).all()
    assert r["group_names"] == ["a", "b"]
    assert r["normal"]["flagged_fwe"] == int((r["normal"]["p_fwe"] <= 0.05).sum())
    q = ss.bh_qvalues(r["normal"]["p"])
    assert np.array_equal(q, r["normal"]["q"])
    t = ss.tfce(r["normal"]["statistic"], r["mean"], F)
    assert np.allclose(t, r["normal"]["tfce"], rtol=1e-12, atol=0)


def test_the_same_on_one_thread(tmp_path):
    V, F, clouds, groups, _ = planted(seed=3)
    np.save(tmp_path / "c.npy", np.array(clouds))
    code = (
        "import sys, numpy as np, sphereshape as ss;"
        f"V, F = ss.icosphere(2); c = np.load(r'{tmp_path / 'c.npy'}');"
        "r = ss.vertex_tests(list(c), F, ['a'] * 6 + ['b'] * 6, permutations=200, seed=4);"
        "sys.stdout.write(r['hotelling']['p'].tobytes().hex() + r['normal']['p_tfce'].tobytes().hex())"
    )
    one = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, RAYON_NUM_THREADS="1"),
                         capture_output=True, text=True, check=True).stdout
    two = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, RAYON_NUM_THREADS="3"),
                         capture_output=True, text=True, check=True).stdout
    assert one == two and len(one) > 100


def test_bad_input_is_an_error():
    V, F, clouds, groups, _ = planted()
    with pytest.raises(ss.SphereshapeError, match="exactly 2 groups"):
        ss.vertex_tests(clouds, F, ["a", "b", "c"] * 4)
    with pytest.raises(ss.SphereshapeError, match="alpha"):
        ss.vertex_tests(clouds, F, groups, alpha=2.0)
    with pytest.raises(ss.SphereshapeError):
        ss.two_sample_tests(clouds, V[:10], F, groups)
    with pytest.raises(ss.SphereshapeError, match=f"{len(V) - 1} values for a mesh of {len(V)}"):
        ss.tfce(np.ones(len(V) - 1), V, F)
    bad = F.copy()
    bad[3, 1] = len(V)
    with pytest.raises(ss.SphereshapeError, match=f"face 3 has vertex {len(V)}"):
        ss.tfce(np.ones(len(V)), V, bad)
    with pytest.raises(ss.SphereshapeError, match="tfce.e"):
        ss.tfce(np.ones(len(V)), V, F, e=0.0)


def test_linear_model_and_adonis_on_arrays():
    rng = np.random.default_rng(2)
    n = 16
    age = rng.uniform(0, 1, n)
    grp = ["a", "b"] * (n // 2)
    y = np.c_[3 * age + 0.1 * rng.standard_normal(n), rng.standard_normal(n)]
    r = ss.linear_model(y, {"group": grp, "age": age}, "age", permutations=999, seed=0)
    assert r["is_t"] and r["df_residual"] == n - 3
    assert r["p_fwe"][0] <= 0.01 and r["p"][1] > 0.01
    assert abs(r["coefficients"][0][0] - 3) < 0.3
    d = np.abs(y[:, :1] - y[:, :1].T)
    a = ss.adonis(d, {"group": grp, "age": age}, by="marginal", permutations=999)
    names = [t["name"] for t in a["terms"]]
    assert names == ["group", "age"] and a["terms"][1]["p_value"] <= 0.01
    with pytest.raises(ss.SphereshapeError, match="not in the design"):
        ss.linear_model(y, {"age": age}, "weight")


def test_model_quality_curves():
    V, F, clouds, groups, _ = planted()
    pts, _ = ss.procrustes_coordinates(clouds, clouds[0])
    q = ss.model_quality(list(pts), samples=100)
    assert len(q["compactness"]) == 11 and abs(q["compactness"][-1] - 1) < 1e-12
    assert len(q["generalization"]) == 10
    assert all(np.diff(q["generalization"]) <= 1e-12)


def test_local_frames_find_a_bump_behind_an_articulation():
    # Every member's upper cap (z > 0.2) turned rigidly about (0, 0, 0.2) by its own random
    # rotation (0.2 to 0.8 rad about a random horizontal axis, both groups), group b with a bump
    # of 0.03 at the north pole: in the global frame the cap's spread hides the bump; in local
    # frames of radius 0.15 √area it is found, and nothing is flagged on the far side.
    V, F = ss.icosphere(3)
    rng = np.random.default_rng(5)
    ang = np.arccos(np.clip(V[:, 2], -1, 1))
    bump = np.where(ang < 0.35, 0.5 * (1 + np.cos(np.pi * ang / 0.35)), 0.0)
    clouds = []
    for i in range(12):
        X = V * (1 + 0.03 * bump * (i >= 6))[:, None]
        a, phi = rng.uniform(0.2, 0.8), rng.uniform(0, 2 * np.pi)
        K = np.array([[0, 0, np.sin(phi)], [0, 0, -np.cos(phi)], [-np.sin(phi), np.cos(phi), 0]])
        R = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K
        up, o = X[:, 2] > 0.2, np.array([0, 0, 0.2])
        X[up] = (X[up] - o) @ R.T + o
        clouds.append(X + 0.002 * rng.standard_normal(V.shape))
    groups = ["a"] * 6 + ["b"] * 6
    g = ss.vertex_tests(clouds, F, groups, permutations=499, seed=1, tfce=False)
    loc = ss.vertex_tests(clouds, F, groups, permutations=499, seed=1, tfce=False, local_radius=0.15)
    assert g["local_radius"] is None and loc["local_radius"] == 0.15
    near, far = ang < 0.15, V[:, 2] < -0.6
    assert (loc["hotelling"]["p_fwe"][near] <= 0.05).all()
    assert (loc["hotelling"]["p_fwe"][far] > 0.05).all()
    assert (g["hotelling"]["p_fwe"][near] > 0.05).all()
    with pytest.raises(ss.SphereshapeError, match="local_radius"):
        ss.vertex_tests(clouds, F, groups, permutations=9, local_radius=1.5)
