"""The pipeline from Python: the chain on meshes of different connectivity, shapes in
correspondence, K detection, the ablation grid and its report, pictures."""

import numpy as np
import pytest

import sphereshape as ss


def test_chain_puts_different_connectivities_in_correspondence(data):
    a = ss.read_mesh(data / "fixtures" / "spot_low.obj")
    b = ss.read_mesh(data / "fixtures" / "spot_keenan.obj")
    members, (K, FK), st = ss.chain([a, b], level=3)
    assert len(members) == 2 and K.shape == (642, 3)
    assert members[0]["points"].shape == (642, 3)
    assert ss.k_level(642, FK) == 3 and ss.k_level(642) is None and ss.k_level(641, FK) is None
    # Two triangulations of the same cow, each parametrized on its own and aligned: ρ = 0.084
    # measured, against 0.27-0.31 between spot and the bunny (docs/results.md); 0.15 separates
    # "the same shape" from "another shape".
    assert ss.distance(members[0]["points"], members[1]["points"]) < 0.15
    assert st["members"][1]["align"]["ambiguous"] in (True, False)
    assert st["members"][0]["align"] is None


def test_load_shapes_checks_the_correspondence(data):
    fam = sorted((data / "family" / "spot_arap").glob("*.obj"))
    s = ss.load_shapes(fam)
    assert s["clouds"].shape[0] == 6 and s["faces"] is not None and s["k_level"] is None
    with pytest.raises(ss.SphereshapeError, match="chain"):
        ss.load_shapes([fam[0], data / "fixtures" / "spot_low.obj"])


def test_ablate_rows_and_report(tmp_path):
    V, F = ss.icosphere(2)
    blob = (V * np.array([2.0, 1.0, 0.7]), F)
    r = ss.ablate([blob], names=["blob"], energies=["log2", "stretch"], flattens=["exp"], guards=[50.0],
                  remesh_level=2, out=tmp_path)
    assert len(r["rows"]) == 2
    for row in r["rows"]:
        assert row["status"] == "ok" and row["flips"] == 0 and row["remesh"]["level"] == 2
    for f in ("results.csv", "results.json", "results.md", "convergence.csv", "summary.png"):
        assert (tmp_path / f).is_file(), f
    # A mesh that is not genus 0 becomes failed rows; the others still run.
    open_v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    open_f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3]])
    r = ss.ablate([blob, (open_v, open_f)], names=["blob", "open"], energies=["log2"], flattens=["exp"],
                  guards=[50.0])
    assert [row["status"] for row in r["rows"]] == ["ok", "failed"]
    assert "boundary" in r["rows"][1]["error"] or "genus" in r["rows"][1]["error"]


def test_render_and_charts(tmp_path):
    V, F = ss.icosphere(3)
    img = ss.render([(V, F), (V, F, V)], texture="checkerboard", labels=["plain", "textured"],
                    size=(400, 200), out=tmp_path / "p.png")
    assert img.shape == (200, 400, 3) and img.dtype == np.uint8
    assert (tmp_path / "p.png").is_file()
    # The textured panel has the checkerboard's two colours, the plain one only grey shades.
    right = img[:, 200:].reshape(-1, 3).astype(int)
    assert (np.abs(right[:, 0] - right[:, 2]) > 60).sum() > 1000
    ss.bar_chart(tmp_path / "c.png", "t", ["a", "b"], {"x": [1.0, 2.0], "y": [2.0, 1.0]})
    assert (tmp_path / "c.png").stat().st_size > 1000
    ss.scatter_chart(tmp_path / "s.png", "t", {"a": ([1.0, 10.0], [2.0, 20.0])}, log_x=True, log_y=True)
    import struct
    png = (tmp_path / "s.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24]) == (900, 600)
    # A log axis refuses a value that is not positive, with the library's message.
    with pytest.raises(ss.SphereshapeError, match="positive"):
        ss.scatter_chart(tmp_path / "bad.png", "t", {"a": ([0.0, 1.0], [1.0, 2.0])}, log_x=True)
    assert not (tmp_path / "bad.png").exists()
    d = ss.defaults()
    assert d["parametrize"]["energy"] == "log2" and d["align"]["level"] == 5
