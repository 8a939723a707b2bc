#!/usr/bin/env bash
# Full validation over every shared mesh: longer than the CI's validation/test_all.sh (415 s measured
# on 2 cores), meant to be run before a release or after a change to a numeric stage.
#
#   bash validation/full_validation.sh [--out DIR] [--only REGEX] [--no-families]
#
#   --out DIR       outputs (default validation/out/full)
#   --only REGEX    only the meshes whose path under the data folder matches (grep -E)
#   --no-families   skip the alignment and family-chain steps
#
# For every .obj under ../shared/data (60 files):
#   - meshes that `sphereshape check` refuses (the MANIFEST's two negative fixtures) must also be
#     refused by `param` with exit code 1 (not a closed genus-0 manifold) and no output file;
#   - every other mesh is parametrized with the default options, and validation/param_reference.py
#     recomputes flips, cover degree, l2 efficiency and every energy from MESH + sphere (numpy,
#     written from the formulas) and must agree with the stats to 1e-9 relative; flips must be 0;
#   - the map is remeshed over K level 5 and validation/remesh_reference.py recomputes the
#     location, interpolation and Hausdorff/RMS distances (numpy/scipy, libigl) and must agree.
# Then validation/align_eval.py on all 24 ground-truth pose pairs and the 3 retriangulated shapes
# with its targets enforced, and validation/family_chain.sh (all 21 horse and cat poses).
# DIR/summary.csv and DIR/summary.md list every mesh (V, energy, l2 efficiency, max Γ/γ, flips,
# cover degree, time, reference agreement, remesh Hausdorff). Exit 0 only if everything passed.
# Env: SPHERESHAPE_VENV (default validation/.venv, created from validation/requirements.txt when
# missing), SPHERESHAPE_DATA (default ../shared/data next to the repository).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
out=validation/out/full
only=''
families=1
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --no-families) families=0; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "full_validation: unknown argument $1" >&2; exit 2 ;;
  esac
done
# shellcheck source=validation/common.sh
. "$root/validation/common.sh"
require_shared_data full_validation
venv=${SPHERESHAPE_VENV:-$root/validation/.venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r validation/requirements.txt
fi
py=$venv/bin/python
step() { printf '\n== %s (%ss)\n' "$1" "$SECONDS"; }

step "release build"
cargo build --release --quiet
bin=target/release/sphereshape
mkdir -p "$out/param" "$out/remesh"
"$bin" icosphere --level 5 -o "$out/k5.obj" > /dev/null

step "every shared mesh: param + independent recomputation, remesh over K level 5 + libigl check"
csv=$out/summary.csv
echo "mesh,status,vertices,energy,l2_efficiency,max_anisotropy,flips,cover_degree,param_time_s,reference,remesh_hausdorff_rel" > "$csv"
failed=0
while IFS= read -r f; do
  rel=${f#"$data"/}
  name=$(echo "${rel%.obj}" | tr '/' '_')
  if ! "$bin" check "$f" > /dev/null 2>&1; then
    rm -f "$out/param/$name.obj"
    set +e
    "$bin" param "$f" -o "$out/param/$name.obj" > /dev/null 2> "$out/param/$name.err"
    rc=$?
    set -e
    # Exit 1: the input was read but is not a closed genus-0 manifold (docs/cli.md).
    if [ "$rc" -eq 1 ] && [ ! -e "$out/param/$name.obj" ]; then
      echo "$rel: refused as it must be: $(head -n 1 "$out/param/$name.err")"
      echo "$rel,refused,,,,,,,,," >> "$csv"
    else
      echo "$rel: FAILED: check refuses it but param exited $rc" >&2
      echo "$rel,FAILED,,,,,,,,," >> "$csv"
      failed=1
    fi
    continue
  fi
  status=ok
  if ! "$bin" param "$f" -o "$out/param/$name.obj" --json "$out/param/$name.json" > /dev/null; then
    echo "$rel: FAILED: param exited non-zero" >&2
    echo "$rel,FAILED,,,,,,,,," >> "$csv"
    failed=1
    continue
  fi
  if ! "$py" validation/param_reference.py "$f" "$out/param/$name.obj" --stats "$out/param/$name.json" \
      --rtol 1e-9 > "$out/param/$name.check.txt"; then
    status=FAILED
    cat "$out/param/$name.check.txt" >&2
  fi
  "$bin" remesh "$f" "$out/param/$name.obj" --level 5 -o "$out/remesh/$name.obj" > /dev/null
  if ! "$py" validation/remesh_reference.py --mesh "$f" --sphere "$out/param/$name.obj" --k "$out/k5.obj" \
      --remesh "$out/remesh/$name.obj" --name "$name" --out "$out/remesh" > "$out/remesh/$name.check.txt"; then
    status=FAILED
    cat "$out/remesh/$name.check.txt" >&2
  fi
  row=$("$py" - "$out/param/$name.json" "$out/remesh/$name.json" "$status" "$rel" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))
r = json.load(open(sys.argv[2]))
status, rel = sys.argv[3], sys.argv[4]
if p["flips"] != 0 or abs(p["cover_degree"] - 1.0) > 1e-9:
    status = "FAILED"
print(",".join(str(x) for x in [
    rel, status, p["vertices"], p["energy"], p["l2_efficiency"], p["max_anisotropy"], p["flips"],
    p["cover_degree"], p["time_s"], "agrees to 1e-9" if status == "ok" else "see log",
    r.get("hausdorff_rel", "")]))
EOF
)
  echo "$row" >> "$csv"
  echo "$row"
  case "$row" in *,FAILED,*) failed=1 ;; esac
done < <(find "$data" -name '*.obj' | LC_ALL=C sort | { if [ -n "$only" ]; then grep -E "$only" || true; else cat; fi; })

"$py" - "$csv" "$out/summary.md" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cols = ["mesh", "status", "vertices", "energy", "l2_efficiency", "max_anisotropy", "flips",
        "cover_degree", "param_time_s", "remesh_hausdorff_rel"]
def fmt(c, v):
    if v == "" or c in ("mesh", "status", "vertices", "flips"):
        return v
    x = float(v)
    return f"{x:.12f}" if c == "cover_degree" else f"{x:.4g}"
with open(sys.argv[2], "w") as f:
    f.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
    for r in rows:
        f.write("| " + " | ".join(fmt(c, r[c]) for c in cols) + " |\n")
ok = [r for r in rows if r["status"] == "ok"]
print(f"{len(ok)} parametrized and checked, {sum(r['status'] == 'refused' for r in rows)} refused, "
      f"{sum(r['status'] == 'FAILED' for r in rows)} failed; table in {sys.argv[2]}")
EOF

if [ "$families" -eq 1 ]; then
step "alignment on every ground-truth pair and retriangulated shape (validation/align_eval.py --enforce)"
"$py" validation/align_eval.py --bin "$bin" --data "$data" --out "$out/align" --spot-arap \
  --horse-poses horse-01 horse-02 horse-03 horse-04 horse-05 horse-06 horse-07 horse-08 horse-09 horse-10 \
  --cat-poses cat-01 cat-02 cat-03 cat-04 cat-05 cat-06 cat-07 cat-08 cat-09 \
  --retriangulated paper/spot_hr.obj paper/bunny_hr.obj fixtures/spot_keenan.obj --enforce || failed=1

step "the whole chain on the horse and cat families (validation/family_chain.sh)"
PYTHON=$py SPHERESHAPE_DATA=$data bash validation/family_chain.sh --bin "$bin" --out "$out/chain" || failed=1
fi

if [ "$failed" -ne 0 ]; then
  step "FAILED (see above; $out/summary.md)"
  exit 1
fi
step "full validation passed ($out/summary.md)"
