"""Cross-checks sphereshape's medical and neuroimaging I/O against the formats' own readers.

Written from the formats' specifications and the readers' documented behaviour, not from the
Rust code:

1. GIfTI: fsaverage5's left white surface (shipped by nilearn) saved by nibabel, read by
   `sphereshape param` and `decimate` (every vertex kept), written back as `.surf.gii`: nibabel
   reads the same faces, and the decimation's vertices are the input's bit for bit.
2. Label maps: an ellipsoid (semi-axes 30, 20, 15 mm) on 0.5 x 0.5 x 2 mm voxels along an
   oblique frame, saved as NIfTI by nibabel, as NRRD (LPS) by pynrrd and as MetaImage by
   SimpleITK from the NIfTI: `sphereshape surface` of each sits where nibabel's affine puts the
   ellipsoid (centre of the enclosed solid, divergence theorem, within 1 mm), encloses its
   volume (within 1 %) and its area (within 3 %; the exact area by quadrature), and the three
   formats give the same surface.
3. Per-vertex values: a study of three label maps writes its mean as `.vtp`, `.vtk` and
   `.surf.gii` + `.func.gii`: vtk's own readers (vtkXMLPolyDataReader, vtkPolyDataReader) and
   nibabel read the same points, faces and values.
4. The worked example of docs/label-maps.md: fsaverage5's left white and pial surfaces through
   `param --values` (a `.func.gii` per-vertex distortion map, equal to the reference's
   area-weighted vertex means to 1e-10), both maps and FreeSurfer's own sphere scored by
   param_reference.py's formulas, and the white surface remeshed over K level 5 as GIfTI.

Prints one line per check and `FAIL ...` for each failed one; exit 1 on any failure.
Usage: python validation/medical_io_check.py [--bin target/release/sphereshape] [--out DIR]
"""

import argparse
import gzip
import json
import pathlib
import subprocess
import sys
import time

import nibabel as nib
import nrrd
import numpy as np
import SimpleITK as sitk
import vtk
from vtk.util.numpy_support import vtk_to_numpy

import param_reference as pr

FAILS = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        FAILS.append(what)


def run(bin_, *args):
    t = time.perf_counter()
    p = subprocess.run([str(bin_), *map(str, args)], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"FAIL sphereshape {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return time.perf_counter() - t


def rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def volume_centroid(v, f):
    """Enclosed volume and centroid of a closed outward-oriented mesh (divergence theorem)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    v6 = np.einsum("ij,ij->i", a, np.cross(b, c))
    vol = v6.sum() / 6.0
    centroid = (v6[:, None] * (a + b + c)).sum(0) / (4.0 * v6.sum())
    return vol, centroid


def area(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()


def ellipsoid_area(a, b, c, n=2000):
    th = (np.arange(n) + 0.5) * np.pi / n
    ph = (np.arange(2 * n) + 0.5) * np.pi / n
    t, p = np.meshgrid(th, ph, indexing="ij")
    st, ct, sp, cp = np.sin(t), np.cos(t), np.sin(p), np.cos(p)
    g = st * np.sqrt(b * b * c * c * st**2 * cp**2 + a * a * c * c * st**2 * sp**2 + a * a * b * b * ct**2)
    return g.sum() * (np.pi / n) ** 2


def gifti_mesh(path):
    img = nib.load(str(path))
    return (img.get_arrays_from_intent("NIFTI_INTENT_POINTSET")[0].data.astype(np.float64),
            img.get_arrays_from_intent("NIFTI_INTENT_TRIANGLE")[0].data.astype(np.int64))


def fsaverage_gifti(bin_, out):
    import nilearn

    src = pathlib.Path(nilearn.__file__).parent / "datasets/data/fsaverage5/white_left.gii.gz"
    img = nib.GiftiImage.from_bytes(gzip.decompress(src.read_bytes()))
    white = out / "white.surf.gii"
    nib.save(img, str(white))
    v0, f0 = gifti_mesh(white)
    sphere = out / "sphere.surf.gii"
    t = run(bin_, "param", white, "-o", sphere)
    stats = json.loads((out / "sphere.surf.json").read_text())
    vs, fs = gifti_mesh(sphere)
    check(np.array_equal(fs, f0), f"fsaverage5 white: param's sphere has nibabel's {len(f0)} faces")
    check(np.abs(np.linalg.norm(vs, axis=1) - 1).max() < 1e-6, "fsaverage5 white: sphere vertices on the unit sphere")
    print(f"     param white.surf.gii: {t:.2f} s, log2 energy {stats['energy']:.4f}, "
          f"mean angle distortion {stats['mean_angle_distortion']:.4f} (1: conformal), flips {stats['flips']}")
    check(stats["flips"] == 0, "fsaverage5 white: 0 flips")
    rt = out / "white_rt.surf.gii"
    run(bin_, "decimate", white, "--vertices", len(v0), "-o", rt)
    v1, f1 = gifti_mesh(rt)
    ids = np.asarray(json.loads((out / "white_rt.surf.json").read_text())["vertex_ids"])
    same = np.array_equal(v1, v0[ids]) and v1.shape == v0.shape
    check(same, "fsaverage5 white: every vertex bit for bit after sphereshape's read and write (nibabel)")
    inverse = np.empty_like(ids)
    inverse[ids] = np.arange(len(ids))
    check(np.array_equal(np.sort(np.sort(inverse[f0], 1), 0), np.sort(np.sort(f1, 1), 0))
          or np.array_equal(f1, f0), "fsaverage5 white: every face after the round trip")


def map_distortion(X, F, S):
    """Per-face (log2 energy, angle distortion, ln area ratio, area) of the map S of (X, F), by
    param_reference's contract (surface scaled to area 4 pi, exponential-map flattening), and
    the per-vertex area-weighted means of the first three (the documented meaning of
    `param --values`)."""
    A0 = 0.5 * np.linalg.norm(np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]), axis=1)
    Xs = X * np.sqrt(4 * np.pi / A0.sum())
    Md, Ms, _ = pr.frames(Xs[F], S[F], "exp")
    d, f, s1, s2, logs = pr.invariants(*pr.jacobian(Md, Ms))
    face = np.stack([pr.per_triangle_energies(d, f, logs, 0.0)["log2"], (s1 / s2 + s2 / s1) / 2, np.log(d)], 1)
    a = Ms[0] * Ms[2] / 2
    w = np.zeros(len(X))
    vert = np.zeros((len(X), 3))
    for k in range(3):
        np.add.at(w, F[:, k], a)
        np.add.at(vert, F[:, k], a[:, None] * face)
    flips = int(pr.flip_mask(S[F])[0].sum())
    return face, a, vert / w[:, None], flips


def fsaverage_maps(bin_, out):
    """The worked example of docs/label-maps.md: fsaverage5's left white and pial surfaces
    parametrized by `param` (with `--values`), both maps and FreeSurfer's own sphere scored by
    the same formulas, the white surface remeshed over K level 5, GIfTI out."""
    import nilearn

    data = pathlib.Path(nilearn.__file__).parent / "datasets/data/fsaverage5"
    fs_sphere = nib.GiftiImage.from_bytes(gzip.decompress((data / "sphere_left.gii.gz").read_bytes()))
    S_fs = fs_sphere.get_arrays_from_intent("NIFTI_INTENT_POINTSET")[0].data.astype(np.float64)
    S_fs /= np.linalg.norm(S_fs, axis=1, keepdims=True)
    for name in ["white", "pial"]:
        img = nib.GiftiImage.from_bytes(gzip.decompress((data / f"{name}_left.gii.gz").read_bytes()))
        surf = out / f"{name}.surf.gii"
        nib.save(img, str(surf))
        X, F = gifti_mesh(surf)
        sphere = out / f"{name}_sphere.surf.gii"
        values = out / f"{name}_distortion.func.gii"
        t = run(bin_, "param", surf, "-o", sphere, "--values", values)
        S, _ = gifti_mesh(sphere)
        ours_face, a, ours_vert, ours_flips = map_distortion(X, F, S / np.linalg.norm(S, axis=1, keepdims=True))
        fs_face, a_fs, _, fs_flips = map_distortion(X, F, S_fs)
        mean = lambda face, a, k: float((face[:, k] * a).sum() / a.sum())
        print(f"     fsaverage5 {name}: param {t:.2f} s; log2 energy {mean(ours_face, a, 0):.4f} against "
              f"FreeSurfer's sphere {mean(fs_face, a_fs, 0):.4f}; mean angle distortion "
              f"{mean(ours_face, a, 1):.4f} against {mean(fs_face, a_fs, 1):.4f}; mean |ln area ratio| "
              f"{float((np.abs(ours_face[:, 2]) * a).sum() / a.sum()):.4f} against "
              f"{float((np.abs(fs_face[:, 2]) * a_fs).sum() / a_fs.sum()):.4f}; flips {ours_flips} against {fs_flips}")
        check(ours_flips == 0, f"fsaverage5 {name}: param's map has 0 flips")
        check(mean(ours_face, a, 0) < mean(fs_face, a_fs, 0),
              f"fsaverage5 {name}: param's map has a lower log2 energy than FreeSurfer's sphere")
        got = nib.load(str(values))
        arrays = {d.meta.get("Name", ""): np.asarray(d.data, dtype=np.float64) for d in got.darrays}
        for k, key in enumerate(["log2_energy", "angle_distortion", "log_area_ratio"]):
            ref = ours_vert[:, k]
            err = np.abs(arrays[key] - ref).max() / max(np.abs(ref).max(), 1e-300) if key in arrays else np.inf
            check(err < 1e-10, f"fsaverage5 {name}: --values {key} (nibabel) equals the reference per vertex ({err:.1e} relative)")
    k5 = out / "white_k5.surf.gii"
    t = run(bin_, "remesh", out / "white.surf.gii", out / "white_sphere.surf.gii", "--level", 5, "-o", k5)
    V5, F5 = gifti_mesh(k5)
    check(len(V5) == 10242 and len(F5) == 20480, f"fsaverage5 white: remesh over K level 5 read by nibabel ({len(V5)} vertices, {t:.2f} s)")


SEMI = np.array([30.0, 20.0, 15.0])
CENTRE = np.array([12.3, -20.7, 35.1])


def ellipsoid_label(out):
    """The ellipsoid as label 3 of a uint8 NIfTI (nibabel), NRRD (pynrrd) and MetaImage
    (SimpleITK); returns the three paths."""
    frame = rotation([1, 2, 3], 0.45)
    q = rotation([-1, 1, 0.5], 0.7)
    lin = frame @ np.diag([0.5, 0.5, 2.0])
    inv = np.linalg.inv(lin)
    mid = inv @ CENTRE
    half = np.sqrt((((inv @ q) * SEMI) ** 2).sum(1))
    lo = np.floor(mid - half) - 4
    dims = (np.ceil(mid + half) + 4 - lo).astype(int) + 1
    affine = np.eye(4)
    affine[:3, :3] = lin
    affine[:3, 3] = lin @ lo
    ijk = np.stack(np.meshgrid(*[np.arange(d) for d in dims], indexing="ij"), -1).reshape(-1, 3)
    w = nib.affines.apply_affine(affine, ijk)
    p = (w - CENTRE) @ q
    inside = ((p / SEMI) ** 2).sum(1) <= 1
    data = np.where(inside, 3, 0).astype(np.uint8).reshape(dims)
    img = nib.Nifti1Image(data, affine)
    img.set_sform(affine, code=2)
    img.set_qform(affine, code=0)
    nii = out / "ellipsoid.nii.gz"
    nib.save(img, str(nii))
    # NRRD in LPS: directions and origin negated in x and y (the NRRD spec's space).
    a = nib.load(str(nii)).affine
    flip = np.diag([-1.0, -1.0, 1.0])
    header = {
        "space": "left-posterior-superior",
        "space directions": (flip @ a[:3, :3]).T,
        "space origin": flip @ a[:3, 3],
        "encoding": "gzip",
    }
    nrrd_path = out / "ellipsoid.nrrd"
    nrrd.write(str(nrrd_path), np.asarray(nib.load(str(nii)).dataobj), header, index_order="F")
    mha = out / "ellipsoid.mha"
    sitk.ProcessObject_SetGlobalWarningDisplay(False)
    sitk.WriteImage(sitk.ReadImage(str(nii)), str(mha), useCompression=True)
    return nii, nrrd_path, mha, nib.load(str(nii)).affine


def label_maps(bin_, out):
    paths = ellipsoid_label(out)
    nii, nrrd_path, mha, affine = paths
    truth_v = 4 / 3 * np.pi * SEMI.prod()
    truth_a = ellipsoid_area(*SEMI)
    surfaces, measures = [], []
    for p in (nii, nrrd_path, mha):
        o = out / (p.name.split(".")[0] + "_" + p.suffix.strip(".") + ".surf.gii")
        t = run(bin_, "surface", p, "--label", "3", "-o", o, "--json", o.with_suffix(".json"))
        v, f = gifti_mesh(o)
        vol, c = volume_centroid(v, f)
        ar = area(v, f)
        surfaces.append(v)
        measures.append((vol, c))
        print(f"     {p.name}: {len(v)} vertices, {t:.2f} s, volume {100 * (vol / truth_v - 1):+.3f} %, "
              f"area {100 * (ar / truth_a - 1):+.3f} %, centre off by {np.linalg.norm(c - CENTRE):.3f} mm")
        check(abs(vol / truth_v - 1) < 0.01, f"{p.name}: volume within 1 %")
        check(abs(ar / truth_a - 1) < 0.03, f"{p.name}: area within 3 %")
        check(np.linalg.norm(c - CENTRE) < 1.0, f"{p.name}: centre within 1 mm of where nibabel's affine puts it")
    # NRRD carries nibabel's affine exactly: the same surface bit for bit. SimpleITK
    # orthonormalizes the direction matrix it reads from the NIfTI, so the MetaImage's affine
    # differs in the last digits and the decimation may keep other vertices: the same solid.
    check(np.array_equal(surfaces[0], surfaces[1]), "NIfTI (nibabel) and NRRD (pynrrd): the same surface bit for bit")
    (v0, c0), (v2, c2) = measures[0], measures[2]
    check(abs(v2 / v0 - 1) < 1e-4 and np.linalg.norm(c2 - c0) < 1e-3,
          f"MetaImage (SimpleITK) and NIfTI: the same solid (volume {abs(v2 / v0 - 1):.1e} relative, "
          f"centre {np.linalg.norm(c2 - c0):.1e} mm apart)")


def vtk_read(path):
    r = vtk.vtkXMLPolyDataReader() if path.suffix == ".vtp" else vtk.vtkPolyDataReader()
    r.SetFileName(str(path))
    if path.suffix == ".vtk":
        r.ReadAllFieldsOn()
        r.ReadAllScalarsOn()
    r.Update()
    pd = r.GetOutput()
    pts = vtk_to_numpy(pd.GetPoints().GetData()).astype(np.float64)
    polys = vtk_to_numpy(pd.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    arrays = {}
    data = pd.GetPointData()
    for k in range(data.GetNumberOfArrays()):
        arrays[data.GetArrayName(k)] = vtk_to_numpy(data.GetArray(k)).astype(np.float64)
    if not arrays and pd.GetFieldData().GetNumberOfArrays():
        fd = pd.GetFieldData()
        for k in range(fd.GetNumberOfArrays()):
            arrays[fd.GetArrayName(k)] = vtk_to_numpy(fd.GetArray(k)).astype(np.float64)
    return pts, polys, arrays


def study_values(bin_, out):
    segs = out / "segs"
    segs.mkdir(exist_ok=True)
    for k, s in enumerate([(10, 8, 6), (11, 8, 5.5), (9, 8.5, 6.5)]):
        dims = [2 * int(np.ceil(a)) + 6 for a in s]
        c = (np.array(dims) - 1) / 2
        g = np.stack(np.meshgrid(*[np.arange(d) for d in dims], indexing="ij"), -1)
        data = ((((g - c) / np.array(s)) ** 2).sum(-1) <= 1).astype(np.uint8) * 2
        nib.save(nib.Nifti1Image(data, np.diag([1.0, 1.0, 1.0, 1.0])), str(segs / f"e{k}.nii.gz"))
    st = out / "study"
    t = run(bin_, "study", segs, "--label", "2", "--level", "2", "--no-register", "--pca-modes", "1", "-o", st)
    print(f"     study of 3 label maps: {t:.2f} s")
    pv, fv, av = vtk_read(st / "mean.vtp")
    pk, fk, ak = vtk_read(st / "mean.vtk")
    gv, gf = gifti_mesh(st / "mean.surf.gii")
    func = nib.load(str(st / "mean.func.gii"))
    gvals = {d.meta.get("Name"): d.data.astype(np.float64) for d in func.darrays}
    check(np.array_equal(pv, pk) and np.array_equal(fv, fk), "mean.vtp and mean.vtk: the same points and faces (vtk)")
    check(np.array_equal(fv, gf) and np.abs(pv - gv).max() <= 1e-6 * np.abs(pv).max(),
          "mean.vtp (vtk) and mean.surf.gii (nibabel): the same surface")
    names = sorted(av)
    check(names == sorted(ak) == sorted(gvals) and len(names) >= 2, f"the same value names everywhere: {names}")
    for n in names:
        check(np.array_equal(av[n], ak[n]), f"{n}: .vtp and .vtk equal (vtk)")
        g = gvals.get(n)
        check(g is not None and np.allclose(g, av[n], rtol=1e-7, atol=0), f"{n}: .func.gii (nibabel) equals .vtp (vtk)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="target/release/sphereshape")
    ap.add_argument("--out", default="validation/out/medical_io")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    fsaverage_gifti(a.bin, out)
    fsaverage_maps(a.bin, out)
    label_maps(a.bin, out)
    study_values(a.bin, out)
    print(f"medical_io_check: {len(FAILS)} failed, {time.perf_counter() - t:.1f} s")
    sys.exit(1 if FAILS else 0)


if __name__ == "__main__":
    main()
