"""The stats of every command with a Python twin have the command line's keys: both serialize
one report struct of the library (CheckStats, DecimateReport, ParamStats, RemeshStats,
AlignStats, RegisterStats, MeanStats, PcaStats, AblationStats, GeodesicStats, H2MeanStats, the
study's summary), so the key sets, nested ones included, are equal. Python adds only the arrays
it returns as numpy (remesh's ``normals``, pca's ``mean`` and ``modes``, the H² mean's ``mean``)
and ablate's ``rows``; a file Python does not write is ``None`` there, standing for whatever the
command line records about it (the geodesic's ``frames`` and ``strip``). Small generated shapes:
seconds."""

import json
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

import sphereshape as ss

# Keys only the Python dict has: arrays returned as numpy, and the ablation's rows (the command
# line writes them to results.json).
PYTHON_ONLY = {
    "remesh": {"normals"},
    "remesh_surface": {"normals"},
    "pca": {"mean", "modes"},
    "ablate": {"rows"},
    "mean --metric h2": {"mean"},
}


def key_paths(x, prefix=""):
    """Every key path of a JSON-like value: dicts recursed, lists of dicts recursed per element
    (their keys united), anything else a leaf."""
    out = set()
    if isinstance(x, dict):
        for k, v in x.items():
            p = f"{prefix}.{k}" if prefix else k
            out.add(p)
            out |= key_paths(v, p)
    elif isinstance(x, list):
        for v in x:
            out |= key_paths(v, prefix + "[]")
    return out


def none_paths(x, prefix=""):
    """The key paths of a JSON-like value whose value is ``None``."""
    out = set()
    if isinstance(x, dict):
        for k, v in x.items():
            p = f"{prefix}.{k}" if prefix else k
            out |= {p} if v is None else none_paths(v, p)
    return out


def assert_same_keys(command, cli_stats, py_stats):
    extra = PYTHON_ONLY.get(command, set())
    py = {k: v for k, v in py_stats.items() if k not in extra}
    assert set(py_stats) >= extra, f"{command}: Python lacks {extra - set(py_stats)}"
    a, b = key_paths(cli_stats), key_paths(py)
    # What the command line records below a key Python has as None (a file it did not write).
    nones = none_paths(py)
    a = {k for k in a if not any(k.startswith(n + ".") or k.startswith(n + "[]") for n in nones)}
    assert a == b, f"{command}: only the CLI has {sorted(a - b)}, only Python has {sorted(b - a)}"


def shape(level, kind):
    V, F = ss.icosphere(level)
    if kind == "blob":
        r = 1.0 + 0.25 * np.sin(3 * V[:, 0]) * np.cos(2 * V[:, 1]) + 0.1 * np.sin(5 * V[:, 2])
        return V * r[:, None] * np.array([2.0, 1.0, 1.0]), F
    if kind == "peanut":
        r = 1.0 - 0.6 * np.exp(-V[:, 0] ** 2 / 0.08)
        return V * np.stack([np.full(len(V), 1.8), r, r], 1), F
    return V * np.array([1.5, 1.0, 0.8]), F


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Three meshes of one connectivity (icosphere level 2, 162 vertices) with their maps."""
    d = tmp_path_factory.mktemp("stats_keys")
    out = {"dir": d}
    for name in ("blob", "peanut", "ellipsoid"):
        V, F = shape(2, name)
        S, _ = ss.parametrize(V, F)
        ss.write_mesh(d / f"{name}.obj", V, F)
        ss.write_mesh(d / f"{name}_sphere.obj", S, F)
        out[name] = (V, F, S)
    return out


def cli_json(cli, path, *args):
    cli(*args)
    return json.loads(path.read_text())


def test_check_keys(inputs, cli):
    d = inputs["dir"]
    V, F, _ = inputs["blob"]
    c = cli_json(cli, d / "check.json", "check", d / "blob.obj", "--json", d / "check.json")
    assert_same_keys("check", c, ss.check(V, F))


def test_decimate_keys(inputs, cli):
    d = inputs["dir"]
    V, F, _ = inputs["blob"]
    c = cli_json(cli, d / "dec.json", "decimate", d / "blob.obj", "--vertices", "50", "-o", d / "dec.obj")
    _, _, p = ss.decimate(V, F, 50)
    assert_same_keys("decimate", c, p)


def test_param_keys(inputs, cli):
    d = inputs["dir"]
    V, F, _ = inputs["blob"]
    c = cli_json(cli, d / "s.json", "param", d / "blob.obj", "-o", d / "s.obj")
    _, p = ss.parametrize(V, F)
    assert_same_keys("param", c, p)
    assert p["input"] is None and c["input"].endswith("blob.obj")


def test_remesh_keys(inputs, cli):
    d = inputs["dir"]
    V, F, S = inputs["blob"]
    c = cli_json(
        cli, d / "r.json", "remesh", d / "blob.obj", d / "blob_sphere.obj", "--level", "2", "-o", d / "r.obj"
    )
    _, p = ss.remesh(V, F, S, 2)
    assert_same_keys("remesh", c, p)


def test_remesh_surface_keys(inputs, cli):
    """``remesh MESH`` without a sphere (the map made for the remesh) and ``remesh_surface``:
    the remesh's keys plus the map's ``parametrization``, and the same map bit for bit."""
    d = inputs["dir"]
    V, F, _ = inputs["blob"]
    c = cli_json(cli, d / "rs.json", "remesh", d / "blob.obj", "--level", "2", "-o", d / "rs.obj",
                 "--sphere-out", d / "rs_sphere.obj")
    P, S, p = ss.remesh_surface(V, F, level=2)
    assert_same_keys("remesh_surface", c, p)
    assert p["parametrization"]["options"]["remesh"] is not None
    assert c["sphere"].endswith("rs_sphere.obj") and p["sphere"] is None
    np.testing.assert_array_equal(ss.read_mesh(d / "rs_sphere.obj")[0], S)
    np.testing.assert_array_equal(ss.read_mesh(d / "rs.obj")[0], P)


def pair_args(d):
    return [d / "blob.obj", d / "blob_sphere.obj", d / "peanut.obj", d / "peanut_sphere.obj", "--level", "2"]


def test_align_keys(inputs, cli):
    d = inputs["dir"]
    (VA, FA, SA), (VB, FB, SB) = inputs["blob"], inputs["peanut"]
    c = cli_json(cli, d / "al.json", "align", *pair_args(d), "--ground-truth", "-o", d / "al.obj")
    _, p = ss.align(VA, FA, SA, VB, FB, SB, level=2, ground_truth=True)
    assert_same_keys("align", c, p)
    assert p["a"] is None and "peak_memory_bytes" in p and "ground_truth" in p


def test_register_keys(inputs, cli):
    d = inputs["dir"]
    (VA, FA, SA), (VB, FB, SB) = inputs["blob"], inputs["peanut"]
    small = ["--sample-level", "2", "--eigenpairs", "20"]
    c = cli_json(cli, d / "reg.json", "register", *pair_args(d), *small, "--ground-truth", "-o", d / "reg.obj")
    _, p = ss.register(VA, FA, SA, VB, FB, SB, level=2, sample_level=2, eigenpairs=20, ground_truth=True)
    assert_same_keys("register", c, p)
    assert set(p["options"]["untangle"]) == {"weight", "rounds", "iterations"}


def three(d):
    return [d / "blob.obj", d / "peanut.obj", d / "ellipsoid.obj"]


def clouds(inputs):
    return [inputs[n][0] for n in ("blob", "peanut", "ellipsoid")]


def test_mean_keys(inputs, cli):
    d = inputs["dir"]
    c = cli_json(cli, d / "mean.json", "mean", *three(d), "-o", d / "mean.obj")
    _, p = ss.mean(clouds(inputs))
    assert_same_keys("mean", c, p)


def test_pca_keys(inputs, cli):
    d = inputs["dir"]
    c = cli_json(cli, d / "pca" / "stats.json", "pca", *three(d), "--modes", "1", "-o", d / "pca")
    assert_same_keys("pca", c, ss.pca(clouds(inputs)))


def test_ablate_keys(inputs, cli):
    d = inputs["dir"]
    V, F, _ = inputs["blob"]
    grid = ["--energies", "log2", "--flatten", "exp", "--guards", "50"]
    c = cli_json(cli, d / "abl" / "stats.json", "ablate", d / "blob.obj", *grid, "-o", d / "abl")
    p = ss.ablate([(V, F)], names=["blob"], energies=["log2"], flattens=["exp"], guards=[50.0], out=d / "abl_py")
    assert_same_keys("ablate", c, p)


def test_h2_geodesic_keys(inputs, cli):
    d = inputs["dir"]
    (VA, F, _), (VB, _, _) = inputs["blob"], inputs["peanut"]
    small = ["--metric", "h2", "--frames", "3", "--no-reparam"]
    c = cli_json(cli, d / "h2geo" / "stats.json", "geodesic", d / "blob.obj", d / "peanut.obj", *small, "-o", d / "h2geo")
    path, p = ss.h2_geodesic(VA, VB, F, frames=3, reparametrize=False)
    assert_same_keys("geodesic --metric h2", c, p)
    assert p["a"] is None and p["strip"] is None and c["strip"]["width"] > 0
    assert path.shape == (3, len(VA), 3) and p["metric"] == "h2"
    # The same solve: the same numbers (the timings and the memory aside).
    for k in ("energy", "distance", "linear_energy", "step_energies", "history", "rotation", "coefficients"):
        assert c[k] == p[k], k
    # The command line's --options reads the keys of defaults()["h2_geodesic"].
    o = ss.defaults()["h2_geodesic"]
    o.update(frames=3, reparametrize=False, coefficients="bend")
    (d / "geo_options.json").write_text(json.dumps(o))
    c2 = cli_json(
        cli, d / "h2geo2" / "stats.json", "geodesic", d / "blob.obj", d / "peanut.obj", "--metric", "h2",
        "--options", d / "geo_options.json", "-o", d / "h2geo2",
    )
    _, p2 = ss.h2_geodesic(VA, VB, F, frames=3, reparametrize=False, coefficients="bend")
    assert c2["energy"] == p2["energy"] and c2["energy"] != c["energy"]
    assert c2["coefficients"] == {"a0": 0.01, "a1": 1.0, "b1": 1.0, "c1": 10.0, "d1": 1.0, "a2": 1.0}
    # Kendall's geodesic: its own row of keys, no H² keys.
    k = cli_json(cli, d / "kgeo" / "stats.json", "geodesic", d / "blob.obj", d / "peanut.obj", "--frames", "3", "-o", d / "kgeo")
    assert k["metric"] == "kendall" and k["distance"] == k["rho"] and "energy" not in k


def test_h2_mean_keys(inputs, cli):
    d = inputs["dir"]
    small = ["--metric", "h2", "--frames", "3", "--no-reparam"]
    c = cli_json(cli, d / "h2mean.json", "mean", *three(d), *small, "-o", d / "h2mean.obj")
    m, p = ss.mean(clouds(inputs), metric="h2", faces=inputs["blob"][1], frames=3, reparametrize=False)
    assert_same_keys("mean --metric h2", c, p)
    assert p["inputs"] is None and p["metric"] == "h2" and np.array_equal(p["mean"], m)
    for k in ("step_energies", "distances", "frechet", "iterations", "coefficients"):
        assert c[k] == p[k], k
    # --options with the keys of defaults()["h2_mean"].
    o = ss.defaults()["h2_mean"]
    o["geodesic"].update(frames=3, reparametrize=False)
    o["frechet"] = False
    (d / "mean_options.json").write_text(json.dumps(o))
    c2 = cli_json(
        cli, d / "h2mean2.json", "mean", *three(d), "--metric", "h2", "--options", d / "mean_options.json",
        "-o", d / "h2mean2.obj",
    )
    assert c2["frechet"] is None and c2["distances"] is None and c2["step_energies"] == c["step_energies"]


def test_study_keys(inputs, cli):
    d = inputs["dir"]
    c = cli_json(cli, d / "st" / "summary.json", "study", *three(d), "--level", "2", "-o", d / "st")
    p = ss.study(three(d), d / "st_py", level=2)
    assert_same_keys("study", c, p)


# --- docs/cli.md's table "Stats keys" against the files the command line writes -------------

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI_DOC = ROOT / "docs" / "cli.md"


def documented_keys():
    """``{subcommand: [key, ...]}`` from the table under "## Stats keys" of docs/cli.md: the
    subcommand is the first cell's backticked word, its keys the backticked words of the third
    cell outside parentheses (a parenthesis describes the key before it or says when it is
    there)."""
    text = CLI_DOC.read_text()
    section = text.split("\n## Stats keys\n", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        assert len(cells) == 3, f"docs/cli.md stats keys: a row needs 3 cells: {line}"
        command = re.match(r"`([a-z][^`]*)`", cells[0]).group(1)
        keys, depth, i, cell = [], 0, 0, cells[2]
        while i < len(cell):
            ch = cell[i]
            if ch == "`":
                j = cell.index("`", i + 1)
                if depth == 0:
                    keys.append(cell[i + 1:j])
                i = j + 1
                continue
            depth += {"(": 1, ")": -1}.get(ch, 0)
            i += 1
        assert depth == 0, f"docs/cli.md stats keys: unbalanced parentheses for {command}"
        rows[command] = keys
    return rows


def subcommands(path):
    """The subcommands `sphereshape --help` lists (clap's own list, without `help`)."""
    out = subprocess.run([str(path), "--help"], capture_output=True, text=True, check=True).stdout
    listed = out.split("Commands:", 1)[1].split("Options:", 1)[0]
    names = [line.split()[0] for line in listed.splitlines() if line.startswith("  ") and line.split()]
    return [n for n in names if n != "help"]


@pytest.fixture(scope="module")
def real_stats(inputs, cli):
    """Every subcommand but ``demo`` run once on the small shapes, with the flags that add the
    keys documented as conditional (``--ground-truth``, ``--png``, ``--texture`` on remeshes
    over K): ``{subcommand: stats dict}``. ``demo`` (tens of seconds) is checked against the
    same table by tests/suite/cli.rs's demo test."""
    d = inputs["dir"] / "doc_keys"
    d.mkdir()
    b, s = inputs["dir"] / "blob.obj", inputs["dir"] / "blob_sphere.obj"
    p, ps = inputs["dir"] / "peanut.obj", inputs["dir"] / "peanut_sphere.obj"
    three_meshes = three(inputs["dir"])
    pair = [b, s, p, ps, "--level", "2"]
    runs = {
        "check": (["check", b, "--json", d / "check.json"], d / "check.json"),
        "decimate": (["decimate", b, "--vertices", "50", "-o", d / "dec.obj", "--record", d / "rec.json"], d / "dec.json"),
        "icosphere": (["icosphere", "--level", "1", "-o", d / "k1.obj"], d / "k1.json"),
        "param": (["param", b, "-o", d / "p.obj"], d / "p.json"),
        "remesh": (["remesh", b, s, "--level", "2", "-o", d / "rb.obj"], d / "rb.json"),
        "align": (["align", *pair, "--ground-truth", "-o", d / "al.obj"], d / "al.json"),
        "register": (
            ["register", *pair, "--sample-level", "2", "--eigenpairs", "20", "--ground-truth", "-o", d / "reg.obj"],
            d / "reg.json",
        ),
        "texture": (["texture", b, s, "-o", d / "tex.obj"], d / "tex.json"),
        "render": (["render", b, p, "-o", d / "ren.png"], d / "ren.json"),
        "ablate": (
            ["ablate", b, "--energies", "log2", "--flatten", "exp", "--guards", "50", "-o", d / "abl"],
            d / "abl" / "stats.json",
        ),
        "distance": (["distance", *three_meshes, "-o", d / "dist.csv"], d / "dist.json"),
        "mean": (["mean", *three_meshes, "-o", d / "mean.obj", "--png", d / "mean.png"], d / "mean.json"),
        "pca": (["pca", *three_meshes, "--modes", "1", "-o", d / "pca"], d / "pca" / "stats.json"),
        "study": (
            ["study", *three_meshes, "--level", "2", "--no-register", "--pca-modes", "1", "-o", d / "st"],
            d / "st" / "summary.json",
        ),
    }
    out = {}
    for command, (args, path) in runs.items():
        cli(*args)
        out[command] = json.loads(path.read_text())
    # The remesh without a sphere, through the map made for it.
    cli("remesh", b, "--level", "2", "-o", d / "rown.obj", "--sphere-out", d / "rown_sphere.obj")
    out["remesh MESH"] = json.loads((d / "rown.json").read_text())
    # The geodesic between two remeshes over K, textured through K, under both metrics.
    cli("remesh", p, ps, "--level", "2", "-o", d / "rp.obj")
    cli("geodesic", d / "rb.obj", d / "rp.obj", "--frames", "3", "--texture", "checkerboard", "-o", d / "geo")
    out["geodesic"] = json.loads((d / "geo" / "stats.json").read_text())
    h2 = ["--metric", "h2", "--frames", "3"]
    cli("geodesic", d / "rb.obj", d / "rp.obj", *h2, "--texture", "checkerboard", "-o", d / "h2geo")
    out["geodesic --metric h2"] = json.loads((d / "h2geo" / "stats.json").read_text())
    cli("mean", *three_meshes, *h2, "--no-reparam", "-o", d / "h2mean.obj", "--png", d / "h2mean.png")
    out["mean --metric h2"] = json.loads((d / "h2mean.json").read_text())
    # The elastic distances write the distance row's keys.
    for metric in ("srnf", "h2"):
        cli("distance", *three_meshes, "--metric", metric, "--no-reparam", "-o", d / f"{metric}.csv")
        out[f"distance --metric {metric}"] = json.loads((d / f"{metric}.json").read_text())
    return out


def test_cli_doc_lists_a_stats_row_for_every_subcommand():
    import os

    path = pathlib.Path(os.environ.get("SPHERESHAPE_BIN", ROOT / "target" / "release" / "sphereshape"))
    if not path.is_file():
        pytest.skip(f"SKIPPED: no sphereshape binary at {path}")
    doc = documented_keys()
    # One row per subcommand, and rows for the variants whose keys differ (`geodesic --metric h2`).
    assert sorted({c.split()[0] for c in doc}) == sorted(subcommands(path)), (
        "docs/cli.md's stats keys table vs sphereshape --help"
    )
    for command, keys in doc.items():
        assert len(keys) == len(set(keys)), f"{command}: a key listed twice in docs/cli.md"


def test_cli_doc_stats_keys_are_the_real_ones(real_stats):
    doc = documented_keys()
    problems = []
    for command, stats in real_stats.items():
        real = list(stats)
        row = command if command in doc else command.split()[0]
        listed = [k for k in doc[row] if k != "peak_memory_bytes" or sys.platform.startswith("linux")]
        if real != listed:
            problems.append(
                f"{command}: only in the file {[k for k in real if k not in listed]}, "
                f"only in docs/cli.md {[k for k in listed if k not in real]}"
                + ("" if set(real) != set(listed) else f", in another order: the file has {real}")
            )
    assert not problems, "docs/cli.md's stats keys differ from the real files:\n" + "\n".join(problems)
