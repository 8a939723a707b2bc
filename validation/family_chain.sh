#!/usr/bin/env bash
# The whole chain on real pose families: param -> align -> remesh over K -> mean, distance, pca,
# geodesic (with pictures), then the Python cross-check of distance and mean on the remeshes.
#
# Usage (from anywhere; needs the release binary, `cargo build --release`):
#   bash validation/family_chain.sh [--subset] [--out DIR] [--bin PATH] [--reuse]
#
#   full (default, ~3-4 min on 2 cores): all 11 poses of family/sumner_horse_closed and all 10 of
#     family/sumner_cat; align at K level 5, remesh over K level 6 (40,962 points); mean, pca and
#     a geodesic strip of the horses; the pairwise distance matrix of the 21 remeshes; pictures.
#   --subset (CI, well under a minute): horse_ref, horse-01, horse-02; align at level 4, remesh at
#     level 4 (2,562 points), no quality report; mean, distance, pca, geodesic strip.
#   --reuse: keep the per-pose outputs (param, align, remesh) already in OUT.
#
# Each family is aligned to its own reference (horse_ref, cat-reference): the Kendall distance
# quotients out rotations itself, so the cat and horse remeshes need no cross-family alignment,
# only the same K. Figures come from the CLI's own `time_s` fields and are collected into
# OUT/figures.md and OUT/figures.json. When a Python with numpy/scipy/geomstats is found
# ($PYTHON, else $SPHERESHAPE_VENV/bin/python, else validation/.venv/bin/python),
# validation/kendall_chain_check.py then recomputes the distances and means from the .npy
# remeshes (numpy from the formulas, scipy, geomstats at a subsample) and fails on disagreement.
# Env: SPHERESHAPE_DATA (default ../shared/data next to the repository).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
subset=0
reuse=0
out=""
bin=$root/target/release/sphereshape
while [ $# -gt 0 ]; do
  case "$1" in
    --subset) subset=1 ;;
    --reuse) reuse=1 ;;
    --out) out=$2; shift ;;
    --bin) bin=$2; shift ;;
    -h|--help) sed -n "2,/^set -euo/p" "$0" | sed "$ d"; exit 0 ;;
    *) echo "family_chain: unknown argument $1" >&2; exit 2 ;;
  esac
  shift
done
# shellcheck source=validation/common.sh
. "$root/validation/common.sh"
require_shared_data family_chain
if [ ! -x "$bin" ]; then
  echo "family_chain: $bin not found; run cargo build --release" >&2
  exit 2
fi
if [ "$subset" = 1 ]; then
  out=${out:-$root/validation/out/chain_subset}
  align_level=4; level=4; quality=--no-quality
  horses=(horse_ref horse-01 horse-02); cats=()
else
  out=${out:-$root/validation/out/chain}
  align_level=5; level=6; quality=""
  horses=(horse_ref horse-01 horse-02 horse-03 horse-04 horse-05 horse-06 horse-07 horse-08 horse-09 horse-10)
  cats=(cat-reference cat-01 cat-02 cat-03 cat-04 cat-05 cat-06 cat-07 cat-08 cat-09)
fi
mkdir -p "$out"
log=$out/chain.log
: > "$log"
run() { echo "+ $*" >> "$log"; "$@" >> "$log"; }

# param, align to the family's first pose, remesh over K: FAMILY_DIR OUT_SUBDIR POSE...
chain_family() {
  local fam=$1 sub=$2; shift 2
  local ref=$1 d=$out/$sub
  mkdir -p "$d"
  for p in "$@"; do
    if [ "$reuse" = 1 ] && [ -f "$d/${p}_k$level.npy" ]; then continue; fi
    run "$bin" param "$fam/$p.obj" -o "$d/${p}_sphere.obj" --json "$d/${p}_sphere.json"
    if [ "$p" = "$ref" ]; then
      cp "$d/${p}_sphere.obj" "$d/${p}_aligned.obj"
    else
      run "$bin" align "$fam/$ref.obj" "$d/${ref}_sphere.obj" "$fam/$p.obj" "$d/${p}_sphere.obj" \
        --level "$align_level" --ground-truth -o "$d/${p}_aligned.obj"
    fi
    # shellcheck disable=SC2086  # $quality is empty or one flag
    run "$bin" remesh "$fam/$p.obj" "$d/${p}_aligned.obj" --level "$level" $quality \
      -o "$d/${p}_k$level.obj" --npy "$d/${p}_k$level.npy"
    echo "  $sub/$p done (${SECONDS}s)"
  done
}

echo "family_chain: $([ "$subset" = 1 ] && echo subset || echo full) -> $out"
chain_family "$data/family/sumner_horse_closed" horse "${horses[@]}"
if [ ${#cats[@]} -gt 0 ]; then
  chain_family "$data/family/sumner_cat" cat "${cats[@]}"
fi

h=$out/horse
hk=(); for p in "${horses[@]}"; do hk+=("$h/${p}_k$level.obj"); done
hn=(); for p in "${horses[@]}"; do hn+=("$h/${p}_k$level.npy"); done
run "$bin" mean "${hk[@]}" -o "$h/mean.obj" --npy "$h/mean.npy" --png "$h/mean.png" --view 75,10
run "$bin" mean "${hk[@]}" --group so3 -o "$h/mean_so3.obj" --npy "$h/mean_so3.npy"
run "$bin" distance "${hn[@]}" -o "$h/distance.csv"
run "$bin" distance "${hn[@]}" --group so3 -o "$h/distance_so3.csv"
run "$bin" pca "${hk[@]}" --modes 3 --view 75,10 -o "$h/pca"
# A side view of the horses (y up, the body along z); the geodesic runs from horse_ref to
# horse-05 (the last pose in the subset).
view=(--view 75,10)
gb=${hk[5]:-${hk[${#hk[@]}-1]}}
run "$bin" geodesic "${hk[0]}" "$gb" --frames 5 "${view[@]}" -o "$h/geodesic"
run "$bin" geodesic "${hk[0]}" "$gb" --frames 5 --texture checkerboard \
  --resolution 1024x512 "${view[@]}" --size 1000x220 -o "$h/geodesic_textured"
if [ ${#cats[@]} -gt 0 ]; then
  all=("${hn[@]}")
  for p in "${cats[@]}"; do all+=("$out/cat/${p}_k$level.npy"); done
  run "$bin" distance "${all[@]}" -o "$out/distance21.csv"
  # The pictures of the README (docs/img/): 4 horse poses and their mean (Figure 9 of Mio, Bowers et al.), from
  # the remeshes and, for comparison, from the raw poses (exact vertex correspondence).
  run "$bin" mean "${hk[1]}" "${hk[2]}" "${hk[3]}" "${hk[4]}" -o "$h/mean4.obj" --png "$h/mean4.png" \
    "${view[@]}" --size 1000x220
  hf=$data/family/sumner_horse_closed
  run "$bin" mean "$hf/horse-01.obj" "$hf/horse-02.obj" "$hf/horse-03.obj" "$hf/horse-04.obj" \
    -o "$h/mean4_raw.obj" --png "$h/mean4_raw.png" "${view[@]}" --size 1000x220
fi

# Figures from the CLI's JSON outputs (plain python3, no third-party module).
python3 - "$out" "$level" "$subset" <<'EOF'
import json, os, sys
out, level, subset = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1"
h = os.path.join(out, "horse")
j = lambda *p: json.load(open(os.path.join(*p)))
rows, fig = [], {"level": level}
mean = j(h, "mean.json")
n = len(mean["mean"]) if "mean" in mean else None
fig["mean"] = {k: mean[k] for k in ("iterations", "gradient_norm", "max_distance", "time_s")}
fig["mean"]["shapes"] = len(mean["inputs"])
rows.append(("Fréchet mean of %d horse poses (O(3))" % len(mean["inputs"]), "%.4f s" % mean["time_s"],
             "%d iterations, tangent-mean norm %.2e, max ρ to the mean %.4f"
             % (mean["iterations"], mean["gradient_norm"], mean["max_distance"])))
d = j(h, "distance.json")
k = len(d["inputs"])
fig["distance_horse"] = {"shapes": k, "pairs": k * (k - 1) // 2, "time_s": d["time_s"]}
rows.append(("distance matrix, %d horses (%d pairs)" % (k, k * (k - 1) // 2), "%.4f s" % d["time_s"],
             "max ρ %.4f" % max(max(r) for r in d["matrix"])))
if os.path.exists(os.path.join(out, "distance21.json")):
    d = j(out, "distance21.json")
    k = len(d["inputs"])
    m = d["matrix"]
    cross = min(m[a][b] for a in range(11) for b in range(11, k))
    within = max(m[a][b] for a in range(k) for b in range(k) if (a < 11) == (b < 11))
    fig["distance21"] = {"shapes": k, "pairs": k * (k - 1) // 2, "time_s": d["time_s"],
                         "min_cross_family": cross, "max_within_family": within}
    rows.append(("distance matrix, 11 horses + 10 cats (%d pairs)" % (k * (k - 1) // 2), "%.4f s" % d["time_s"],
                 "min horse–cat ρ %.4f, max within a family %.4f" % (cross, within)))
p = j(h, "pca", "stats.json")
fig["pca"] = {"time_s": p["time_s"], "explained": p["explained"][:3]}
rows.append(("tangent PCA of the horses (mean + Gram)", "%.4f s" % p["time_s"],
             "first 3 modes explain " + ", ".join("%.1f %%" % (100 * e) for e in p["explained"][:3])))
g = j(h, "geodesic", "stats.json")
name = lambda p: os.path.basename(p).rsplit("_k", 1)[0]
rows.append(("geodesic %s → %s, 5 frames" % (name(g["a"]), name(g["b"])), "%.4f s" % g["time_s"], "ρ = %.4f" % g["rho"]))
fig["geodesic"] = {"rho": g["rho"], "time_s": g["time_s"]}
stage = {"param": [], "align": [], "remesh": []}
for fam in ("horse", "cat"):
    d = os.path.join(out, fam)
    if not os.path.isdir(d):
        continue
    for f in sorted(os.listdir(d)):
        if f.endswith("_sphere.json"):
            stage["param"].append(j(d, f)["time_s"])
        elif f.endswith("_aligned.json"):
            stage["align"].append(j(d, f)["time_s"])
        elif f.endswith("_k%d.json" % level):
            stage["remesh"].append(j(d, f)["time_s"])
for s, t in stage.items():
    if t:
        fig[s] = {"runs": len(t), "min_s": min(t), "max_s": max(t), "total_s": sum(t)}
        rows.append(("%s (per pose, %d runs)" % (s, len(t)), "%.2f–%.2f s" % (min(t), max(t)), "total %.1f s" % sum(t)))
json.dump(fig, open(os.path.join(out, "figures.json"), "w"), indent=1)
with open(os.path.join(out, "figures.md"), "w") as f:
    f.write("| step (K level %d, %d points) | time_s | result |\n|---|---|---|\n" % (level, 10 * 4**level + 2))
    for r in rows:
        f.write("| %s | %s | %s |\n" % r)
print(open(os.path.join(out, "figures.md")).read())
EOF

py=${PYTHON:-}
for c in "${SPHERESHAPE_VENV:-}/bin/python" "$root/validation/.venv/bin/python"; do
  if [ -z "$py" ] && [ -x "$c" ]; then py=$c; fi
done
if [ -n "$py" ]; then
  GEOMSTATS_BACKEND=numpy "$py" validation/kendall_chain_check.py --bin "$bin" --dir "$h" \
    --out "$out/check" "${hn[@]}"
else
  echo "SKIPPED kendall_chain_check.py: no Python venv (set PYTHON or SPHERESHAPE_VENV)"
fi
echo "family_chain: done in ${SECONDS}s -> $out/figures.md"
