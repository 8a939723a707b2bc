"""Registration from Python: a bijective output (flips and cover degree checked here in numpy),
recovery of a known smooth reparametrization, the command line's output bit for bit, groupwise
registration, the chain with registration, errors."""

import numpy as np
import pytest

import sphereshape as ss

# Small options for generated shapes of a few hundred vertices (the defaults are for level 5).
SMALL = {"eigenpairs": 30, "sample_level": 3}


def peanut(level):
    V, F = ss.icosphere(level)
    r = 1.0 - 0.6 * np.exp(-V[:, 0] ** 2 / 0.08)
    return V * np.stack([np.full(len(V), 1.8), r, r], 1), F


def blob(level):
    V, F = ss.icosphere(level)
    r = 1.0 + 0.25 * np.sin(3 * V[:, 0]) * np.cos(2 * V[:, 1]) + 0.1 * np.sin(5 * V[:, 2])
    return V * r[:, None] * np.array([2.0, 1.0, 1.0]), F


def map_checks(S, F):
    """Flipped faces (det ≤ 0) and cover degree (Van Oosterom–Strackee solid angles / 4π)."""
    a, b, c = S[F[:, 0]], S[F[:, 1]], S[F[:, 2]]
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = 1 + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, c) + np.einsum("ij,ij->i", c, a)
    return int((det <= 0).sum()), float((2 * np.arctan2(det, den)).sum() / (4 * np.pi))


def known_map(S):
    """A rotation after a smooth displacement (|∇| ≈ 0.16 < 1), projected back to the sphere."""
    d = 0.08 * np.stack([np.sin(2 * S[:, 2]), np.sin(2 * S[:, 0]), np.sin(2 * S[:, 1])], 1)
    q = S + d
    q /= np.linalg.norm(q, axis=1)[:, None]
    t = 0.9
    R = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    return q @ R.T


@pytest.fixture(scope="module")
def pair():
    V, F = blob(3)
    SA, _ = ss.parametrize(V, F)
    SB = known_map(SA)
    assert map_checks(SB, F)[0] == 0, "the known map must be bijective"
    return V, F, SA, SB


def test_register_is_bijective_and_recovers_the_correspondence(pair):
    V, F, SA, SB = pair
    SR, st = ss.register(V, F, SA, V, F, SB, level=3)
    assert SR.shape == SB.shape
    flips, degree = map_checks(SR, F)
    assert flips == 0 and st["flips"] == 0
    assert abs(degree - 1) < 1e-9
    np.testing.assert_allclose(np.linalg.norm(SR, axis=1), 1.0, atol=1e-12)
    # Same mesh on both sides: the true registered map is A's own sphere points (mean chord
    # 0.76 before, 0.0068 measured after with the default options).
    before = np.linalg.norm(SB - SA, axis=1).mean()
    after = np.linalg.norm(SR - SA, axis=1).mean()
    assert before > 0.5
    assert after < 0.01, (before, after)
    assert st["options"]["eigenpairs"] == 100 and st["options"]["align"]["level"] == 3
    for key in ("time_s", "iterations", "objective_before", "objective_after", "log2_before",
                "log2_after", "rotation"):
        assert key in st


def test_register_equals_the_cli(pair, cli, tmp_path):
    V, F, SA, SB = pair
    SR, _ = ss.register(V, F, SA, V, F, SB, level=3, **SMALL)
    for name, X in (("m", V), ("sa", SA), ("sb", SB)):
        ss.write_mesh(tmp_path / f"{name}.obj", X, F)
    m, sa, sb, out = (tmp_path / f"{n}.obj" for n in ("m", "sa", "sb", "out"))
    cli("register", m, sa, m, sb, "--level", 3, "--eigenpairs", 30, "--sample-level", 3, "-o", out)
    SC, _ = ss.read_mesh(out)
    assert np.array_equal(SC, SR)


def test_register_group_members_are_bijective(pair):
    V, F, SA, SB = pair
    g = ss.register_group([(V, F, SA), (V, F, SB)], level=3, max_rounds=1, align={"level": 3}, **SMALL)
    assert len(g["spheres"]) == 2
    assert g["mean"].shape == (642, 3) and g["remeshes"].shape == (2, 642, 3)
    for S in g["spheres"]:
        flips, degree = map_checks(S, F)
        assert flips == 0 and abs(degree - 1) < 1e-9
    st = g["stats"]
    assert st["flips"] == 0 and len(st["rounds"]) == 2 and st["options"]["max_rounds"] == 1


def test_chain_with_registration():
    a, b = peanut(2), blob(2)
    members, (K, _), st = ss.chain([a, b], level=2,
                                   register={"pairwise": SMALL, "max_rounds": 1})
    assert K.shape == (162, 3) and st["registration"]["flips"] == 0
    for (_, F), m in zip((a, b), members):
        flips, degree = map_checks(m["registered_sphere"], F)
        assert flips == 0 and abs(degree - 1) < 1e-9
        assert m["points"].shape == (162, 3)
    _, _, plain = ss.chain([a, b], level=2)
    assert plain["registration"] is None


def test_defaults_name_the_registration_options():
    d = ss.defaults()
    assert d["register"]["eigenpairs"] == 100 and d["register_group"]["max_rounds"] == 2
    assert d["chain"]["register"] is None


def test_register_errors(pair):
    V, F, SA, SB = pair
    with pytest.raises(ss.SphereshapeError, match="B"):
        ss.register(V, F, SA, V, F, SB[:-1], level=3, **SMALL)
    with pytest.raises(ss.SphereshapeError, match="eigen_pairs"):
        ss.register(V, F, SA, V, F, SB, level=3, eigen_pairs=30)
    with pytest.raises(ss.SphereshapeError, match="eigenpairs"):
        ss.register(V, F, SA, V, F, SB, level=3, eigenpairs=1)
    with pytest.raises(ss.SphereshapeError, match="at least 2"):
        ss.register_group([(V, F, SA)], level=3, **SMALL)
