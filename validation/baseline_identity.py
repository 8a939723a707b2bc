"""The project's baseline run, for changes that must not change results (refactors): the same
commands through two builds of the command line, every output compared byte for byte.

The run (about 25 s a build on 2 cores), on `family/spot_arap` of ../shared/data (2,930
vertices a pose): `param` of two poses; `remesh` of one over K level 4; `align` and `register`
of the second onto the first; a `study` of the six poses in two groups of three over K level 3
(199 permutations; registration, per-vertex tests and pictures at their defaults); an H²
`geodesic` (`--metric h2 --chain 3 --frames 5`). Both builds write to the same folder, one after
the other, so that the paths written into the outputs are the same.

What may differ: the timing and memory keys of the statistics JSON (keys containing `time`,
`seconds`, `memory`, `peak`, `rss`, or ending in `_s`), the same keys in the study's cache
entries (their SHA-256 header covers them, so it is skipped: the payload is compared), and the
seconds printed in the study's reports (Markdown and HTML). Everything else, meshes, sphere
maps, `.npy` arrays, PNG pictures, CSV tables, the viewer's data, must be identical.

Usage: python validation/baseline_identity.py --before BIN --after BIN [--data DIR] [--work DIR]
Prints one line per differing file and a count; exits 1 if any file differs.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

TIMING = re.compile(r"(time|_s$|seconds|memory|peak|rss)")
MAGIC = b"sscache2"
HEADER = 8 + 32  # magic, SHA-256 of the payload (src/pipeline/cache.rs)


def run(binary: str, data: Path, out: Path) -> None:
    """The baseline commands through `binary`, into `out` (emptied first)."""
    d = data / "family" / "spot_arap"
    a, b = d / "spot-arap-00-reference.obj", d / "spot-arap-05-leg-lift.obj"
    if out.exists():
        shutil.rmtree(out)
    groups = {"left": ["00-reference", "01-head-left", "02-head-right"],
              "right": ["03-head-down", "04-head-up", "05-leg-lift"]}
    for g, poses in groups.items():
        (out / "groups" / g).mkdir(parents=True)
        for p in poses:
            os.symlink(d / f"spot-arap-{p}.obj", out / "groups" / g / f"spot-arap-{p}.obj")
    o = str(out)
    steps = [
        ["param", str(a), "-o", f"{o}/a_sphere.obj"],
        ["param", str(b), "-o", f"{o}/b_sphere.obj"],
        ["remesh", str(a), f"{o}/a_sphere.obj", "--level", "4", "-o", f"{o}/a_k4.obj"],
        ["align", str(a), f"{o}/a_sphere.obj", str(b), f"{o}/b_sphere.obj", "-o", f"{o}/b_aligned.obj"],
        ["register", str(a), f"{o}/a_sphere.obj", str(b), f"{o}/b_sphere.obj", "-o", f"{o}/b_registered.obj"],
        ["study", f"{o}/groups/left", f"{o}/groups/right", "--level", "3", "--permutations", "199", "-o", f"{o}/study"],
        ["geodesic", str(a), str(b), "--chain", "3", "--metric", "h2", "--frames", "5", "-o", f"{o}/h2"],
    ]
    for s in steps:
        subprocess.run([binary, "-q", *s], check=True, stdout=subprocess.DEVNULL)


def strip(x):
    """A JSON value without its timing and memory keys."""
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if not TIMING.search(k)}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x


def mask(text: str) -> str:
    """A report with its seconds masked: "17.1 s" and the members table's time column."""
    text = re.sub(r"\d+(\.\d+)? s\b", "T s", text)
    text = re.sub(r"\| [\d.]+ (\| [^|]*\|)$", r"| T \1", text, flags=re.M)
    return re.sub(r"<td>[\d.]+</td>(<td[^>]*>[^<]*(<[^t][^<]*)*</td></tr>)", r"<td>T</td>\1", text)


def same(path: Path, x: bytes, y: bytes) -> bool:
    if x == y:
        return True
    if path.suffix == ".json":
        if x[:8] == MAGIC and y[:8] == MAGIC:
            x, y = x[HEADER:], y[HEADER:]
        try:
            return strip(json.loads(x)) == strip(json.loads(y))
        except (ValueError, UnicodeDecodeError):
            return False
    if path.suffix in (".md", ".html"):
        return mask(x.decode()) == mask(y.decode())
    return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True, help="the command line built before the change")
    ap.add_argument("--after", required=True, help="the command line built after it")
    ap.add_argument("--data", default=str(Path(__file__).resolve().parent.parent.parent / "shared" / "data"))
    ap.add_argument("--work", default="validation/out/baseline", help="where the runs are written")
    a = ap.parse_args()
    data, work = Path(a.data), Path(a.work).resolve()
    if not (data / "family" / "spot_arap").is_dir():
        print(f"baseline_identity: {data}/family/spot_arap not found", file=sys.stderr)
        return 2
    out = work / "out"
    runs = {}
    for name, binary in (("before", a.before), ("after", a.after)):
        run(binary, data, out)
        if (work / name).exists():
            shutil.rmtree(work / name)
        out.rename(work / name)
        runs[name] = work / name
    differ = identical = 0
    for p in sorted(runs["before"].rglob("*")):
        if p.is_dir() or p.is_symlink():
            continue
        q = runs["after"] / p.relative_to(runs["before"])
        if not q.exists():
            print(f"MISSING {q}")
            differ += 1
        elif same(p, p.read_bytes(), q.read_bytes()):
            identical += 1
        else:
            print(f"DIFFERS {p.relative_to(runs['before'])}")
            differ += 1
    extra = [q for q in runs["after"].rglob("*") if q.is_file() and not (runs["before"] / q.relative_to(runs["after"])).exists()]
    for q in extra:
        print(f"NEW {q.relative_to(runs['after'])}")
    print(f"{identical} files identical (timing and memory keys aside), {differ} differ, {len(extra)} new")
    return 1 if differ or extra else 0


if __name__ == "__main__":
    sys.exit(main())
