#!/usr/bin/env python3
"""Time the numpy reference of the Kendall core on the operations of benches/kendall.rs.

Usage:
    python validation/kendall_bench.py [--json OUT.json]

One BLAS thread (OPENBLAS_NUM_THREADS=1 etc., set before numpy is imported): the Rust code is
compared per core, and with default threading numpy oversubscribes a 2-core machine (the Frechet
mean of 5 shapes took 0.4-0.7 s instead of 30-50 ms). The formulas are those of
validation/kendall_reference.py (imported, so both scripts time and check the same code).
Run it right after `cargo bench --bench kendall` so both see the same machine load.

Operations (n = 40,962 points, pre-shapes as input): distance in O(3) and SO(3), geodesic of 10
frames, Karcher and full Procrustes means of 11 shapes (tangent-mean norm <= 1e-12, as the Rust
default), tangent PCA of 11 shapes at a given mean, pairwise matrix of 21 shapes (210 pairs).
"""

import json
import os
import sys
import timeit

for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
            "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[var] = "1"

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import kendall_reference as ref  # noqa: E402

N = 40962


def timed(name, fn, number, repeat, results):
    times = np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    results[name] = {"min_ms": 1e3 * times.min(), "median_ms": 1e3 * float(np.median(times))}
    print(f"{name:32s} min {1e3 * times.min():9.3f} ms   median {1e3 * np.median(times):9.3f} ms",
          flush=True)


def main():
    out_json = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
    try:
        from threadpoolctl import threadpool_info
        for info in threadpool_info():
            print(f"# {info.get('internal_api')} {info.get('version')} "
                  f"threads={info.get('num_threads')} arch={info.get('architecture')}")
    except ImportError:
        print("# threadpoolctl not installed; BLAS threads forced to 1 through the environment")
    print(f"# numpy {np.__version__}, n = {N}")

    rng = np.random.default_rng(2026)
    clouds = np.concatenate([ref.make_clouds(N, rng)[: ref.N_MEAN] for _ in range(2)])[:21]
    ps = [ref.preshape(x) for x in clouds]
    eleven = ps[:11]
    ts = np.linspace(0.0, 1.0, 10)
    mu, it, gn, rhos = ref.karcher_mean(eleven, "O3", tol=1e-12)
    print(f"# Karcher mean of 11: {it} iterations, tangent-mean norm {gn:.2e}, max rho {rhos.max():.3f}")

    def pairwise():
        return [ref.distances(ps[i], ps[j], "O3")[0] for i in range(21) for j in range(i + 1, 21)]

    results = {}
    timed("distance_O3_preshapes_n40962", lambda: ref.distances(ps[0], ps[1], "O3"), 200, 7, results)
    timed("distance_SO3_preshapes_n40962", lambda: ref.distances(ps[0], ps[1], "SO3"), 200, 7, results)
    timed("geodesic_10_frames_n40962", lambda: ref.geodesic(ps[0], ps[1], "O3", ts), 20, 7, results)
    timed("karcher_mean_11_n40962", lambda: ref.karcher_mean(eleven, "O3", tol=1e-12), 1, 7, results)
    timed("procrustes_mean_11_n40962", lambda: ref.gpa_mean(eleven, "O3", tol=1e-12), 1, 7, results)
    timed("tangent_pca_11_n40962", lambda: ref.tangent_pca(eleven, mu, "O3"), 1, 7, results)
    timed("pairwise_21_n40962", pairwise, 1, 5, results)
    if out_json:
        with open(out_json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
