#!/usr/bin/env bash
# Runs ALL tests from nothing: creates the Python venv from validation/requirements.txt, checks
# format, lints and docs, builds the release binary, installs the Python module into the venv
# (`pip install .`) and checks its type stubs (mypy.stubtest), writes the Python reference
# outputs, runs cargo test (release: the numeric tests are heavy) with the references required,
# the Python module's pytest suite and examples, then the Python cross-checks that call our CLI.
# Every line that starts with FAIL fails the run; figures that are reported but not enforced
# never print FAIL.
# Usage: bash validation/test_all.sh            (from anywhere; works on a fresh clone)
# Env:   SPHERESHAPE_VENV    venv folder (default validation/.venv)
#        SPHERESHAPE_REQUIRE_DATA=1  fail instead of skipping when ../shared/data is absent
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
venv=${SPHERESHAPE_VENV:-$root/validation/.venv}
py=$(command -v python3.11 || command -v python3)
if ! "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "test_all: Python 3.11 is required (found $("$py" --version 2>&1))" >&2
  exit 2
fi

step() { printf '\n== %s (%ss)\n' "$1" "$SECONDS"; }

step "python venv ($venv)"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r validation/requirements.txt
export SPHERESHAPE_VENV=$venv
# The binding crate's build finds this interpreter (pyo3), the same one pip installs into.
export PYO3_PYTHON=$venv/bin/python

step "format and lints (library, command line, Python bindings)"
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets --quiet -- -D warnings
# Doc comments are part of the API contract: broken intra-doc links fail too.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --lib --quiet

step "the library alone: cargo test --lib --no-default-features (no clap, indicatif, anyhow, plotters, png, fonts)"
cargo test --release --no-default-features --lib --quiet

step "release build: the command line, every test target and the examples (one compilation of the library)"
# `cargo test --no-run` builds target/release/sphereshape with the same features as the tests,
# so the library compiles once for both (a separate `cargo build` would compile it again
# without the dev-dependencies' features).
cargo test --release --no-run --quiet

step "python module: pip install . (maturin, abi3 wheel; reuses the release build's library)"
t0=$SECONDS
# The binding crate's `cli` feature builds the library with the command line's features (the
# library's code does not depend on them), so maturin finds every crate already compiled.
MATURIN_PEP517_ARGS="--features cli" "$venv/bin/pip" install --quiet --disable-pip-version-check .
echo "installed in $((SECONDS - t0)) s; import time: $("$venv/bin/python" -c 'import time; t = time.perf_counter(); import sphereshape; print(f"{time.perf_counter() - t:.3f} s")')"

step "python module: type stubs against the installed module (mypy.stubtest)"
# The annotated sources of sphereshape and sphereshape.distributed type-check (mypy builds them
# as their own stubs), and every name of the compiled sphereshape._sphereshape has a stub in
# _sphereshape.pyi with the runtime's signature, and every stub a runtime name. Run outside the repository so that the installed package is the one checked.
(cd "$venv" && "$venv/bin/python" -m mypy.stubtest sphereshape) || { echo "FAIL: mypy.stubtest sphereshape"; exit 1; }

data=$root/../shared/data
if [ -f "$data/MANIFEST.md" ]; then
  step "python references (trimesh, pymeshlab)"
  "$venv/bin/python" validation/check_reference.py --data "$data" --out validation/out
  export SPHERESHAPE_REQUIRE_REFERENCE=1
elif [ "${SPHERESHAPE_REQUIRE_DATA:-0}" = "1" ]; then
  echo "test_all: ../shared/data is required but missing" >&2
  exit 2
else
  echo "SKIPPED python references: ../shared/data not found"
fi

step "python references (numpy, scipy, geomstats: Kendall shape space)"
GEOMSTATS_BACKEND=numpy "$venv/bin/python" validation/kendall_reference.py --out validation/out/kendall

step "python references (numpy, scipy: the SRNF and H² elastic metrics, from docs/elastic.md)"
"$venv/bin/python" validation/elastic_reference.py --self-test
"$venv/bin/python" validation/elastic_check.py --summary validation/out/elastic_check.json

step "cargo test --release"
cargo test --release

step "python module: pytest (python/tests, with a 2-worker Dask LocalCluster and headless Chromium) and the examples on a subset"
# The study's report is opened in a real browser; Debian's Chromium when absent.
if ! command -v chromium >/dev/null 2>&1; then
  (apt-get update -qq && apt-get install -y -qq chromium >/dev/null) || echo "test_all: could not install chromium"
fi
export SPHERESHAPE_BIN=$root/target/release/sphereshape
(cd "$root" && "$venv/bin/python" -m pytest -q python/tests)
if [ -f "$data/MANIFEST.md" ]; then
  "$venv/bin/python" examples/ablation.py --subset --out "$root/validation/out/examples/ablation"
  "$venv/bin/python" examples/horse_mean.py --subset --out "$root/validation/out/examples/horse_mean"
fi

if [ -f "$data/MANIFEST.md" ]; then
  # Enforced: counts, topology, and Hausdorff within 1.25x of pymeshlab with vertex-subset
  # placement (the same family as our half-edge collapses). Reported, not enforced: the ratio to
  # pymeshlab's default optimal placement, and the timings (noisy on shared machines).
  step "decimation vs pymeshlab (validation/decimation_compare.py)"
  "$venv/bin/python" validation/decimation_compare.py --bin target/release/sphereshape --data "$data" --out validation/out --quality-ref subset
fi
if [ -f "$data/MANIFEST.md" ]; then
  step "parametrization vs the independent Python recomputation (validation/param_reference.py)"
  mkdir -p validation/out/param
  for m in spot_keenan spot_low blub_low bunny_low hand_lowres_closed penguin wingnut; do
    target/release/sphereshape param "$data/fixtures/$m.obj" -o "validation/out/param/$m.obj" --json "validation/out/param/$m.json"
    "$venv/bin/python" validation/param_reference.py "$data/fixtures/$m.obj" "validation/out/param/$m.obj" \
      --stats "validation/out/param/$m.json" --rtol 1e-9 > "validation/out/param/$m.check.txt" \
      || { cat "validation/out/param/$m.check.txt"; exit 1; }
    tail -n 1 "validation/out/param/$m.check.txt"
  done
  step "remeshing vs the independent Python recomputation (validation/remesh_reference.py, libigl)"
  mkdir -p validation/out/remesh
  for l in 4 5 6; do target/release/sphereshape icosphere --level $l -o "validation/out/remesh/k$l.obj" > /dev/null; done
  for m in spot_low bunny_low; do
    target/release/sphereshape remesh "$data/fixtures/$m.obj" "validation/out/param/$m.obj" --level 5 \
      -o "validation/out/remesh/${m}_k5.obj" > /dev/null
    "$venv/bin/python" validation/remesh_reference.py --mesh "$data/fixtures/$m.obj" --sphere "validation/out/param/$m.obj" \
      --k validation/out/remesh/k5.obj --remesh "validation/out/remesh/${m}_k5.obj" --name "${m}_k5" --out validation/out/remesh
  done
  # The remesh target case: paper/bunny_hr over K level 6 the README's way, through the map
  # `remesh` makes for it (time and Hausdorff printed by the CLI), checked with libigl.
  target/release/sphereshape remesh "$data/paper/bunny_hr.obj" --level 6 \
    --sphere-out validation/out/remesh/bunny_hr_sphere.obj -o validation/out/remesh/bunny_hr_k6.obj
  "$venv/bin/python" validation/remesh_reference.py --mesh "$data/paper/bunny_hr.obj" --sphere validation/out/remesh/bunny_hr_sphere.obj \
    --k validation/out/remesh/k6.obj --remesh validation/out/remesh/bunny_hr_k6.obj --name bunny_hr_k6 --out validation/out/remesh
fi
if [ -f "$data/MANIFEST.md" ]; then
  # Enforced: on every ground-truth pair the aligned correspondence error is within 1.5x of the
  # oracle rotation's and below half the identity's; on the retriangulated bunny below half the
  # identity's error.
  step "alignment: ground truth on spot_arap + 2 horse poses, bunny_hr vs its isotropic remesh (validation/align_eval.py)"
  "$venv/bin/python" validation/align_eval.py --bin target/release/sphereshape --data "$data" --out validation/out/align \
    --spot-arap --horse-poses horse-01 horse-05 --retriangulated paper/bunny_hr.obj --enforce
  # Enforced: every map bijective (0 flips, cover degree 1), no pair above 6 (geodesic error
  # x100 of sqrt(area)), no pair above 10 without a warning. The whole benchmark: without --subset.
  step "correspondence of independently meshed shapes: 2 tosca5k pairs, 1 re-triangulated pose (validation/correspondence_bench.py --subset)"
  "$venv/bin/python" validation/correspondence_bench.py --subset --enforce --max-error 6 --bin target/release/sphereshape \
    --data "$data" --out validation/out/correspondence
  step "Kendall chain on remeshed horse poses vs numpy, scipy, geomstats (validation/family_chain.sh --subset)"
  PYTHON=$venv/bin/python bash validation/family_chain.sh --subset --bin target/release/sphereshape
fi
# Enforced: the pseudo-F equal to scikit-bio's to 1e-12, the p-values within Monte-Carlo error.
step "PERMANOVA and nearest-neighbour classification vs scikit-bio and numpy (validation/permanova_check.py)"
"$venv/bin/python" validation/permanova_check.py
# Enforced: GIfTI bit for bit through nibabel; label-map surfaces where nibabel's affine puts
# them (volume 1 %, area 3 %, centre 1 mm); the study's per-vertex values equal in vtk and nibabel.
step "label maps, GIfTI and VTK vs nibabel, pynrrd, SimpleITK, vtk (validation/medical_io_check.py)"
"$venv/bin/python" validation/medical_io_check.py --bin target/release/sphereshape --out validation/out/medical_io
# Enforced: every per-vertex statistic, BH q-value, TFCE map, Procrustes coordinate, linear-model
# coefficient and t/F, PERMANOVA-of-a-design sum of squares and the model-quality curves equal
# to the numpy/scipy/statsmodels formulas to 1e-10; permutation p-values within Monte Carlo error.
step "per-vertex tests, covariate models, model quality vs numpy, scipy, statsmodels (validation/vertex_reference.py)"
"$venv/bin/python" validation/vertex_reference.py
step "all tests passed"
