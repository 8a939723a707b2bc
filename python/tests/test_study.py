"""Studies and the distributed engine: tiles on a 2-worker LocalCluster equal the in-process
matrix bit for bit (also with a worker killed during the matrix), a study with failures and its
report (opened in headless Chromium), the cache on a rerun, and the study on Dask equal to the
in-process one."""

import json
import os
import pathlib
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import sphereshape as ss
from sphereshape import distributed as sd

ROOT = pathlib.Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "validation" / "out" / "python"


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c, distributed.Client(c) as client:
        yield client


def clouds_on_disk(tmp, k, n, seed=1):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(n, 3))
    paths, arrays = [], []
    for i in range(k):
        c = base + 0.05 * rng.normal(size=base.shape)
        p = tmp / f"c{i:03d}.npy"
        np.save(p, c)
        paths.append(str(p))
        arrays.append(c)
    return paths, arrays


def test_tiles_equal_the_in_process_matrix_bitwise(cluster, tmp_path):
    paths, arrays = clouds_on_disk(tmp_path, 45, 2562)
    inproc = ss.distance_matrix(arrays)
    np.testing.assert_array_equal(inproc, sd.distance_matrix(paths))
    for block in (1, 7, 16, 64):
        np.testing.assert_array_equal(inproc, sd.distance_matrix(paths, client=cluster, block=block))
    np.testing.assert_array_equal(inproc, sd.distance_matrix(arrays, client=cluster, block=10))


def test_a_worker_killed_during_the_matrix_gives_the_same_matrix(cluster, tmp_path):
    paths, arrays = clouds_on_disk(tmp_path, 120, 10242, seed=2)
    inproc = ss.distance_matrix(arrays)
    result = {}

    def run():
        result["m"] = sd.distance_matrix(paths, client=cluster, block=12)

    t = threading.Thread(target=run)
    t.start()
    time.sleep(1.0)
    victim = sorted(cluster.scheduler_info()["workers"])[0]
    pid = cluster.run(os.getpid, workers=[victim])[victim]
    # The worker process is killed outright (SIGKILL, as by the OOM killer); its nanny starts a
    # new one, and Dask reruns the tiles it held or was computing.
    os.kill(pid, 9)
    t.join(timeout=300)
    assert not t.is_alive()
    np.testing.assert_array_equal(inproc, result["m"])


def study_inputs(data, tmp):
    horses = data / "family" / "sumner_horse_closed"
    garbage = tmp / "garbage.obj"
    garbage.write_text("this is not a mesh\n")
    return [horses / "horse_ref.obj", horses / "horse-01.obj", horses / "horse-02.obj",
            data / "fixtures" / "negative_torus_genus1.obj", garbage]


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    if os.environ.get("SPHERESHAPE_REQUIRE_DATA") == "1":
        pytest.fail("headless Chromium is required (the test command installs it) but not found")
    pytest.skip("SKIPPED: no Chromium to open the report")


def open_in_chromium(report: pathlib.Path, shot: pathlib.Path):
    """Loads the report in headless Chromium: a copy with a script that counts the images that
    loaded, dumped after the load event; and a screenshot."""
    probe = report.with_name("report_probe.html")
    html = report.read_text()
    script = ("<script>window.addEventListener('load',function(){var im=document.images,ok=0,bad=[];"
              "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;else bad.push(im[i].src);}"
              "var d=document.createElement('div');d.id='probe';d.textContent='images '+im.length+' loaded '+ok+' broken '+bad.join(' ');"
              "document.body.appendChild(d);});</script>")
    probe.write_text(html.replace("</body>", script + "</body>"))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={report.parent / 'chromium-profile'}"]
    exe = chromium()
    dom = subprocess.run([exe, *flags, "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120).stdout
    subprocess.run([exe, *flags, "--window-size=1400,2600", f"--screenshot={shot}", report.as_uri()],
                   capture_output=True, text=True, timeout=120)
    probe.unlink()
    return dom


def test_a_study_with_failures_its_report_and_the_cache(data, tmp_path):
    out = tmp_path / "study"
    ins = study_inputs(data, tmp_path)
    t0 = time.perf_counter()
    s = ss.study(ins, out, level=4)
    first = time.perf_counter() - t0
    status = {m["name"]: (m["status"], m.get("error", "")) for m in s["shapes"]}
    assert status["horse_ref"][0] == "ok" and status["horse-02"][0] == "ok"
    assert status["negative_torus_genus1"][0] == "failed" and "genus 1" in status["negative_torus_genus1"][1]
    assert status["garbage"][0] == "failed" and "garbage.obj" in status["garbage"][1]
    assert s["names"] == ["horse_ref", "horse-01", "horse-02"]
    d = np.array(s["distances"])
    assert d.shape == (3, 3) and np.array_equal(d, d.T)
    # The report in a real browser: every picture loads, the table is there.
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    dom = open_in_chromium(out / "report.html", ARTIFACTS / "study_report.png")
    assert 'id="members"' in dom and "genus 1" in dom
    n = len(s["pictures"])
    assert f"images {n} loaded {n} broken" in dom, dom[-500:]
    assert (ARTIFACTS / "study_report.png").stat().st_size > 10_000
    # The rerun hits the cache: nothing recomputed, a fraction of the time.
    t0 = time.perf_counter()
    again = ss.study(ins, out, level=4)
    second = time.perf_counter() - t0
    assert all(m["param"]["cached"] for m in again["shapes"] if m["status"] == "ok")
    assert again["distances"] == s["distances"]
    assert second < 0.5 * first, (first, second)


def test_the_study_on_dask_equals_the_in_process_study(cluster, data, tmp_path):
    ins = study_inputs(data, tmp_path)[:3]
    a = ss.study(ins, tmp_path / "a", level=3)
    b = ss.study(ins, tmp_path / "b", client=cluster, level=3)
    assert a["distances"] == b["distances"]
    assert a["names"] == b["names"]
    np.testing.assert_array_equal(np.load(tmp_path / "a" / "mean.npy"), np.load(tmp_path / "b" / "mean.npy"))
    many = sd.param_many([str(p) for p in ins], tmp_path / "c", client=cluster)
    assert [m["status"] for m in many] == ["ok"] * 3
    # The in-process study of the same meshes into that folder reuses the cluster's maps.
    c = ss.study(ins, tmp_path / "c", level=3)
    assert all(m["param"]["cached"] for m in c["shapes"])
    assert c["distances"] == a["distances"]


def test_importing_sphereshape_imports_neither_the_distributed_module_nor_dask():
    code = (
        "import sys, sphereshape as ss\n"
        "assert 'sphereshape.distributed' not in sys.modules and 'dask' not in sys.modules\n"
        "assert ss.distributed.default_block(10, 2) == 5 and 'sphereshape.distributed' in sys.modules\n"
        "assert 'dask' not in sys.modules\n"
        "try:\n    ss.no_such_name\nexcept AttributeError as e:\n    assert 'no_such_name' in str(e)\n"
        "else:\n    raise SystemExit('no AttributeError')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_study_register_takes_true_false_none_or_options(tmp_path):
    """``register=True`` is the groupwise registration with its default options, ``False`` and
    ``None`` turn it off, a dict gives options; anything else is refused before any work."""
    names = []
    for name, scale in (("a", (2.0, 1.0, 1.0)), ("b", (1.5, 1.0, 0.8)), ("c", (1.0, 1.2, 0.7))):
        V, F = ss.icosphere(2)
        ss.write_mesh(tmp_path / f"{name}.obj", V * (1 + 0.2 * np.sin(3 * V[:, :1])) * np.array(scale), F)
        names.append(tmp_path / f"{name}.obj")
    for value in (False, None):
        s = ss.study(names, tmp_path / f"off_{value}", level=2, register=value)
        assert s["options"]["register"] is None
        assert all("register" not in m for m in s["shapes"])
    small = {"max_rounds": 0, "pairwise": {"eigenpairs": 20, "sample_level": 2, "align": {"level": 2}}}
    s = ss.study(names, tmp_path / "dict", level=2, register=small)
    assert s["options"]["register"]["max_rounds"] == 0
    assert s["options"]["register"]["pairwise"]["eigenpairs"] == 20
    assert all(m["register"]["flips"] == 0 for m in s["shapes"])
    # True is the default options: the same JSON as the library's default goes to the study.
    seen = {}
    real = ss._rs.study

    def capture(inputs, out, options):
        seen["options"] = json.loads(options)
        raise ss.SphereshapeError("captured")

    try:
        ss._rs.study = capture
        with pytest.raises(ss.SphereshapeError, match="captured"):
            ss.study(names, tmp_path / "true", level=2, register=True)
    finally:
        ss._rs.study = real
    assert seen["options"]["register"] == {}
    with pytest.raises(ss.SphereshapeError, match="register must be"):
        ss.study(names, tmp_path / "bad", level=2, register="yes")
