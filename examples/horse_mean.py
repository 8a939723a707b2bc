"""The Karcher mean of a family of horse poses from raw meshes: each pose parametrized, aligned to
the first and remeshed over the icosphere K (the chain), then the Fréchet mean in Kendall's shape
space, the distances to it, and a picture of the poses aligned onto the mean with the mean in the
last panel.

    python examples/horse_mean.py [--data ../shared/data] [--out examples_out/horse_mean] [--subset]

--subset (used by the test command): two poses over K level 3.
"""

import argparse
import pathlib

import numpy as np

import sphereshape as ss


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    root = pathlib.Path(__file__).resolve().parents[1]
    ap.add_argument("--data", default=root.parent / "shared" / "data", type=pathlib.Path)
    ap.add_argument("--out", default=root / "examples_out" / "horse_mean", type=pathlib.Path)
    ap.add_argument("--subset", action="store_true")
    a = ap.parse_args()
    fam = a.data / "family" / "sumner_horse_closed"
    poses = ["horse_ref", "horse-01"] if a.subset else ["horse_ref", "horse-01", "horse-02", "horse-03", "horse-04"]
    level = 3 if a.subset else 5
    a.out.mkdir(parents=True, exist_ok=True)

    meshes = [ss.read_mesh(fam / f"{p}.obj") for p in poses]
    members, (K, FK), stats = ss.chain(meshes, level=level)
    clouds = [m["points"] for m in members]
    for p, m in zip(poses, stats["members"]):
        warn = "; ".join(m["warnings"])
        print(f"{p:<10} parametrized in {m['param']['time_s']:.2f} s (log² {m['param']['energy']:.3f})"
              + (f", aligned by {m['align']['rotation_angle_deg']:.1f}°" if m["align"] else ", the reference")
              + (f" — {warn}" if warn else ""))
    mu, mst = ss.mean(clouds)
    print(f"Karcher mean of {len(clouds)} poses over K level {level} ({K.shape[0]} points): "
          f"{mst['iterations']} iterations, tangent-mean norm {mst['gradient_norm']:.1e}, "
          f"ρ to the mean {', '.join(f'{d:.3f}' for d in mst['distances'])}")
    np.save(a.out / "mean.npy", mu)
    size = np.mean([np.linalg.norm(c - c.mean(0)) for c in clouds])
    ss.write_mesh(a.out / "mean.obj", mu * size, FK)
    panels = []
    for c in clouds:
        frames = ss.geodesic(mu, c, [1.0])  # the pose optimally aligned onto the mean
        panels.append((frames[0] * size, FK))
    panels.append((mu * size, FK))
    ss.render(panels, labels=poses + ["mean"], view=(75, 10), up="y", size=(220 * len(panels), 240),
              out=a.out / "mean.png")
    print(f"wrote {a.out}/mean.obj, mean.npy, mean.png")


if __name__ == "__main__":
    main()
