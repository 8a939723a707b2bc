"""Studies and the distributed engine: tiles on a 2-worker LocalCluster equal the in-process
matrix bit for bit (also with a worker killed during the matrix), a study with failures and its
report (opened in headless Chromium, its 3D viewer through SwiftShader's WebGL), the cache on a
rerun, and the study on Dask equal to the in-process one."""

import json
import os
import pathlib
import re
import shutil
import struct
import subprocess
import sys
import threading
import time
import zlib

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


@pytest.fixture(scope="module")
def failures_study(data, tmp_path_factory):
    """The study of 3 horses at level 4 with two failing inputs (made once for the module):
    its folder, inputs, summary and the seconds it took."""
    tmp = tmp_path_factory.mktemp("failures")
    out = tmp / "study"
    ins = study_inputs(data, tmp)
    t0 = time.perf_counter()
    s = ss.study(ins, out, level=4)
    return out, ins, s, time.perf_counter() - t0


def test_a_study_with_failures_its_report_and_the_cache(failures_study):
    out, ins, s, first = failures_study
    status = {m["name"]: (m["status"], m.get("error", "")) for m in s["shapes"]}
    assert status["horse_ref"][0] == "ok" and status["horse-02"][0] == "ok"
    assert status["negative_torus_genus1"][0] == "failed" and "genus 1" in status["negative_torus_genus1"][1]
    assert status["garbage"][0] == "failed" and "garbage.obj" in status["garbage"][1]
    assert s["names"] == ["horse_ref", "horse-01", "horse-02"]
    d = np.array(s["distances"])
    assert d.shape == (3, 3) and np.array_equal(d, d.T)
    # The report in a real browser: every picture loads (embedded), the table is there.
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


# WebGL in headless Chromium without a GPU: ANGLE over SwiftShader, opted in explicitly (the
# automatic software fallback is deprecated and prints a console warning).
WEBGL_FLAGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
WINDOW = "--window-size=1400,900"

# Collects uncaught errors, rejected promises and console errors or warnings from the start of
# the page, then (once the viewer is ready or failed, or after 10 s) moves the viewer's slider
# to its last frame, drags on the canvas and turns the wheel, and writes what it saw into
# <pre id="viewer-probe"> for --dump-dom.
VIEWER_PROBE = """<script>(function(){var log=[];
addEventListener('error',function(e){log.push('error: '+e.message)});
addEventListener('unhandledrejection',function(e){log.push('rejection: '+(e.reason&&e.reason.message||e.reason))});
['error','warn'].forEach(function(k){var o=console[k];console[k]=function(){log.push(k+': '+Array.prototype.join.call(arguments,' '));return o.apply(console,arguments)}});
var t0=Date.now();
function done(){var out={ready:!!window.viewerReady,failed:window.viewerFailed||null,log:log};
var c=document.getElementById('viewer-canvas');
if(c){var r=c.getBoundingClientRect();out.canvas=[r.left+scrollX,r.top+scrollY,r.width,r.height];
var q=document.getElementById('viewer').getBoundingClientRect();out.section=[q.left+scrollX,q.top+scrollY,q.width,q.height];
out.status=document.getElementById('viewer-status').textContent;
out.options=document.querySelectorAll('#viewer-select option').length}
if(window.viewerReady){var s=document.getElementById('viewer-slider');out.slider_hidden=document.getElementById('viewer-frame').hidden;
var a=c.toDataURL();s.value=s.max;s.dispatchEvent(new Event('input'));
out.slider_changed=a!==c.toDataURL();out.hash=location.hash;out.frame_label=document.getElementById('viewer-frame-label').textContent;
var b=c.toDataURL(),r0=c.getBoundingClientRect(),p={pointerId:7,clientX:r0.left+100,clientY:r0.top+100,bubbles:true};
c.dispatchEvent(new PointerEvent('pointerdown',p));p.clientX+=60;p.clientY+=20;c.dispatchEvent(new PointerEvent('pointermove',p));c.dispatchEvent(new PointerEvent('pointerup',p));
out.drag_changed=b!==c.toDataURL();b=c.toDataURL();c.dispatchEvent(new WheelEvent('wheel',{deltaY:-300,bubbles:true,cancelable:true}));out.wheel_changed=b!==c.toDataURL()}
var d=document.createElement('pre');d.id='viewer-probe';d.textContent=JSON.stringify(out);document.body.appendChild(d)}
function poll(){if(window.viewerReady||window.viewerFailed||Date.now()-t0>10000)done();else setTimeout(poll,100)}
addEventListener('load',function(){setTimeout(poll,0)});})();</script>"""


def chromium_viewer(page: pathlib.Path, hash_: str, profile: pathlib.Path, *mode):
    """Runs headless Chromium with WebGL on `page` + `hash_` (`--dump-dom` or `--screenshot=…`
    in `mode`), console messages logged to stderr; returns (stdout, the console lines)."""
    flags = ["--headless", "--no-sandbox", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", *WEBGL_FLAGS, WINDOW, "--enable-logging=stderr", "--v=0",
             "--virtual-time-budget=15000"]
    r = subprocess.run([chromium(), *flags, *mode, page.as_uri() + hash_],
                       capture_output=True, text=True, timeout=120)
    return r.stdout, [line for line in r.stderr.splitlines() if ":CONSOLE" in line]


def probe_viewer(report: pathlib.Path, hash_: str, html: str = ""):
    """The probe's findings on a copy of `report` (or on the page `html` beside it) at `hash_`,
    and the console lines Chromium logged."""
    page = report.with_name("report_viewer_probe.html")
    page.write_text((html or report.read_text()).replace("<head>", "<head>" + VIEWER_PROBE, 1))
    dom, console = chromium_viewer(page, hash_, report.parent / "chromium-profile", "--dump-dom")
    page.unlink()
    m = re.search(r'<pre id="viewer-probe">(.*?)</pre>', dom, re.S)
    assert m, dom[-2000:]
    return json.loads(m.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&")), console


def read_png(path: pathlib.Path) -> np.ndarray:
    """An 8-bit RGB or RGBA non-interlaced PNG (as Chromium writes screenshots) as an
    h × w × channels uint8 array, with numpy and zlib only."""
    b = path.read_bytes()
    assert b[:8] == b"\x89PNG\r\n\x1a\n"
    i, idat = 8, b""
    while i < len(b):
        n, kind = struct.unpack(">I4s", b[i:i + 8])
        body = b[i + 8:i + 8 + n]
        if kind == b"IHDR":
            w, h, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and color in (2, 6) and interlace == 0, (depth, color, interlace)
        elif kind == b"IDAT":
            idat += body
        i += 12 + n
    bpp = 3 if color == 2 else 4
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + w * bpp)
    img = np.zeros((h, w * bpp), np.uint8)
    prev = np.zeros(w * bpp, np.uint8)
    for y in range(h):
        f, row = raw[y, 0], raw[y, 1:]
        if f == 0:
            cur = row.copy()
        elif f == 1:  # Sub: a running sum per channel
            cur = (np.cumsum(row.reshape(w, bpp).astype(np.int64), axis=0) % 256).astype(np.uint8).ravel()
        elif f == 2:  # Up
            cur = row + prev
        else:  # Average or Paeth: sequential along the row
            cur = bytearray(row.tobytes())
            up = prev.tolist()
            for x in range(w * bpp):
                a = cur[x - bpp] if x >= bpp else 0
                if f == 3:
                    cur[x] = (cur[x] + ((a + up[x]) >> 1)) & 255
                else:
                    c = up[x - bpp] if x >= bpp else 0
                    p = a + up[x] - c
                    pa, pb, pc = abs(p - a), abs(p - up[x]), abs(p - c)
                    cur[x] = (cur[x] + (a if pa <= pb and pa <= pc else up[x] if pb <= pc else c)) & 255
            cur = np.frombuffer(bytes(cur), np.uint8)
        img[y] = cur
        prev = cur
    return img.reshape(h, w, bpp)[:, :, :3]


def write_png(path: pathlib.Path, rgb: np.ndarray):
    """An h × w × 3 uint8 array as an RGB PNG (filter 0), with zlib only."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))
    chunk = lambda kind, body: (struct.pack(">I", len(body)) + kind + body
                                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def viewer_entries(report: pathlib.Path):
    """The viewer's entries embedded in `report`: (section, label, frame count)."""
    m = re.search(r'<script type="application/json" id="viewer-data">(.*?)</script>', report.read_text(), re.S)
    assert m
    return [(e["section"], e["label"], len(e["frames"])) for e in json.loads(m.group(1))["shapes"]]


def test_the_report_viewer_turns_the_shapes_in_webgl(failures_study):
    out, _, s, _ = failures_study
    report = out / "report.html"
    html = report.read_text()
    # One self-contained file: nothing fetched, three.js and the data inline.
    # (the one URL is three.js's name of the XHTML namespace, not an address)
    assert "https://" not in html and "http://" not in html.replace('"http://www.w3.org/1999/xhtml"', "")
    assert not re.search(r'src="(?!data:image/png;base64,)', html)
    entries = viewer_entries(report)
    n, modes = len(s["names"]), len(s["pca"]["variance"])
    sections = [e[0] for e in entries]
    assert sections == ["means"] + ["members"] * n + ["modes"] * min(3, modes) + ["geodesics"], sections
    assert [e[1] for e in entries[1:1 + n]] == s["names"]
    mode = sections.index("modes")
    assert entries[mode][2] == 5 and entries[-1][2] == 5
    ARTIFACTS.mkdir(parents=True, exist_ok=True)

    # The probe catches an error: a page whose module script throws is reported, by the page
    # and by Chromium's console log.
    broken, console = probe_viewer(report, "", '<!DOCTYPE html><html><head></head><body>'
                                   '<script type="module">throw new Error("probe self-check")</script></body></html>')
    assert any("probe self-check" in line for line in broken["log"]), broken
    assert any("probe self-check" in line for line in console), console

    # The viewer starts at the hash's entry and frame with no console message at all, and its
    # slider changes the picture.
    found, console = probe_viewer(report, f"#viewer={mode}&frame=0")
    assert found["ready"] and not found["failed"] and found["status"] == "", found
    assert found["log"] == [] and console == [], (found["log"], console)
    assert found["options"] == len(entries) and found["slider_hidden"] is False
    assert found["slider_changed"] and found["drag_changed"] and found["wheel_changed"], found
    assert found["hash"] == f"#viewer={mode}&frame=4" and found["frame_label"] == "+2σ", found

    # Screenshots of two frames of the first mode: the canvas is drawn (many colours, a good
    # part of it not background) and the frames differ.
    x, y, w, h = (round(v) for v in found["canvas"])
    assert y + h <= 900, found["canvas"]  # in the window without scrolling
    crops = {}
    for name, hash_ in [("mode_-2sd", f"#viewer={mode}&frame=0"), ("mode_+2sd", f"#viewer={mode}&frame=4")]:
        shot = ARTIFACTS / f"study_viewer_{name}.png"
        shot.unlink(missing_ok=True)
        _, console = chromium_viewer(report, hash_, out / "chromium-profile", f"--screenshot={shot}")
        assert console == [], console
        img = read_png(shot)
        crop = img[y + 2:y + h - 2, x + 2:x + w - 2].astype(np.int64)
        crops[name] = crop
        colours = len(np.unique(crop.reshape(-1, 3) @ np.array([65536, 256, 1])))
        drawn = np.mean(np.any(crop < 250, axis=2))
        assert colours > 100 and drawn > 0.03, (name, colours, drawn)
    changed = np.mean(np.any(np.abs(crops["mode_-2sd"] - crops["mode_+2sd"]) > 8, axis=2))
    assert changed > 0.01, changed
    # The viewer section alone, for the docs (docs/img/report_viewer.png is a copy of one).
    sx, sy, sw, sh = (round(v) for v in found["section"])
    shot = read_png(ARTIFACTS / "study_viewer_mode_+2sd.png")
    part = shot[max(0, sy - 8):sy + sh + 8, max(0, sx - 16):sx + min(sw, 1000) + 16]
    write_png(ARTIFACTS / "report_viewer.png", np.ascontiguousarray(part))


def test_the_report_viewer_opens_framed_and_resets_to_its_first_frame(failures_study):
    """validation/viewer_framing.py (its own probe, from the page's public hooks): the first
    frame's shape fills 90 % of the canvas along the side it fills first (the viewer fits the
    projected bounding box to 0.90; pixels of the antialiased silhouette may add a few), a drag
    and a wheel turn change it, and a double click returns to the very same pixels."""
    out, _, _, _ = failures_study
    r = subprocess.run([sys.executable, str(ROOT / "validation" / "viewer_framing.py"),
                        str(out / "report.html"), "--min-fill", "0.8"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (r.stdout, r.stderr)
    found = json.loads(r.stdout.strip().splitlines()[-1])
    assert 0.88 <= found["fill_limiting_side"] <= 0.92, found
    assert found["turned_changed"] > 0 and found["reset_differs"] == 0, found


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
