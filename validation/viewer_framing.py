"""How the 3D viewer of a study's report.html opens, measured in headless Chromium (WebGL over
SwiftShader): the share of the canvas the first frame's shape covers (the bounding box of the
non-background pixels, over the canvas's shorter side and along the side it fills first), and
whether a drag then a double click (reset) returns to the very same pixels.

    python validation/viewer_framing.py study/report.html [--entry N] [--min-fill 0.8]

Prints one JSON line; exits 1 when the shape covers less than --min-fill of the canvas's
shorter side or the reset does not return to the first frame. Written from the page's public
hooks (window.viewerReady, window.viewerShow), not from the Rust code.
"""
import argparse
import json
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

PROBE = """<script>(function(){
function shot(c){var t=document.createElement('canvas');t.width=c.width;t.height=c.height;
var g=t.getContext('2d');g.drawImage(c,0,0);return g.getImageData(0,0,t.width,t.height);}
function bbox(im){var x0=1e9,y0=1e9,x1=-1,y1=-1,d=im.data;
for(var y=0;y<im.height;y++)for(var x=0;x<im.width;x++){var i=4*(y*im.width+x);
if(d[i]<235||d[i+1]<235||d[i+2]<235){if(x<x0)x0=x;if(x>x1)x1=x;if(y<y0)y0=y;if(y>y1)y1=y;}}
return x1<0?[0,0]:[x1-x0+1,y1-y0+1];}
function same(a,b){var n=0;for(var i=0;i<a.data.length;i++)if(Math.abs(a.data[i]-b.data[i])>2)n++;return n;}
function run(){var c=document.getElementById('viewer-canvas');if(ENTRY>0)window.viewerShow(ENTRY,0);
var a=shot(c),b=bbox(a),W=a.width,H=a.height;
var r=c.getBoundingClientRect(),p={pointerId:7,clientX:r.left+100,clientY:r.top+100,bubbles:true};
c.dispatchEvent(new PointerEvent('pointerdown',p));p.clientX+=80;p.clientY+=30;
c.dispatchEvent(new PointerEvent('pointermove',p));c.dispatchEvent(new PointerEvent('pointerup',p));
c.dispatchEvent(new WheelEvent('wheel',{deltaY:-300,bubbles:true,cancelable:true}));
var turned=same(a,shot(c));c.dispatchEvent(new MouseEvent('dblclick',{bubbles:true}));
var back=same(a,shot(c));
var out={canvas:[W,H],shape:b,fill_shorter_side:Math.max(b[0],b[1])/Math.min(W,H),
fill_limiting_side:Math.max(b[0]/W,b[1]/H),turned_changed:turned,reset_differs:back,
framing:window.viewerFraming?window.viewerFraming():null};
var d=document.createElement('pre');d.id='framing';d.textContent=JSON.stringify(out);document.body.appendChild(d);}
var t0=Date.now();function poll(){if(window.viewerReady)run();else if(Date.now()-t0<20000)setTimeout(poll,100);}
addEventListener('load',function(){setTimeout(poll,0)});})();</script>"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("report", type=pathlib.Path)
    ap.add_argument("--entry", type=int, default=0)
    ap.add_argument("--min-fill", type=float, default=0.8)
    a = ap.parse_args()
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    if exe is None:
        sys.exit("viewer_framing: no Chromium")
    with tempfile.TemporaryDirectory() as tmp:
        page = pathlib.Path(tmp) / "probe.html"
        html = a.report.read_text()
        page.write_text(html.replace("</body>", PROBE.replace("ENTRY", str(a.entry)) + "</body>"))
        flags = ["--headless", "--no-sandbox", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={tmp}/profile", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--window-size=1400,900", "--virtual-time-budget=20000",
                 "--dump-dom"]
        dom = subprocess.run([exe, *flags, page.as_uri()], capture_output=True, text=True, timeout=300).stdout
    m = re.search(r'<pre id="framing">(.*?)</pre>', dom, re.S)
    if not m:
        sys.exit("viewer_framing: the viewer did not become ready")
    out = json.loads(m.group(1).replace("&quot;", '"'))
    print(json.dumps(out))
    ok = out["fill_shorter_side"] >= a.min_fill and out["reset_differs"] == 0 and out["turned_changed"] > 0
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
