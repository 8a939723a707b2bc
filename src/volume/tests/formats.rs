//! The readers of each format against their own readers' conventions (nibabel's affines,
//! pynrrd's and ITK's LPS), and malformed or truncated files refused with a message that says
//! what is wrong.

use super::*;

#[test]
fn nifti_qform_and_default_affines_follow_nibabel() {
    let dims = [4, 5, 6];
    let mut b = nifti1(dims, &[[0.0; 4]; 3], &[0u8; 120]);
    // sform_code 0, qform_code 1: a rotation of 90° about z (b = c = 0, d = sin 45°), zooms
    // 2, 3, 4, qfac −1 (pixdim[0]), offsets 10, 20, 30.
    b[254..256].copy_from_slice(&0i16.to_le_bytes());
    b[252..254].copy_from_slice(&1i16.to_le_bytes());
    let s = std::f32::consts::FRAC_1_SQRT_2;
    for (k, x) in [0.0, 0.0, s, 10.0, 20.0, 30.0].iter().enumerate() {
        b[256 + 4 * k..260 + 4 * k].copy_from_slice(&x.to_le_bytes());
    }
    for (k, x) in [-1.0f32, 2.0, 3.0, 4.0].iter().enumerate() {
        b[76 + 4 * k..80 + 4 * k].copy_from_slice(&x.to_le_bytes());
    }
    let m = nifti::parse_nifti(Path::new("q.nii"), &b).unwrap();
    let want = [
        [0.0, -3.0, 0.0, 10.0],
        [2.0, 0.0, 0.0, 20.0],
        [0.0, 0.0, -4.0, 30.0],
    ];
    for (row, want_row) in m.affine.iter().zip(&want) {
        for (x, w) in row.iter().zip(want_row) {
            assert!((x - w).abs() < 1e-6, "{:?}", m.affine);
        }
    }
    // Neither code: nibabel's shape_zoom_affine, x flipped, origin at the centre.
    b[252..254].copy_from_slice(&0i16.to_le_bytes());
    let m = nifti::parse_nifti(Path::new("q.nii"), &b).unwrap();
    let want = [
        [-2.0, 0.0, 0.0, 3.0],
        [0.0, 3.0, 0.0, -6.0],
        [0.0, 0.0, 4.0, -10.0],
    ];
    assert_eq!(m.affine, want);
}

#[test]
fn nifti_gz_file_is_read() {
    let dir = std::env::temp_dir().join(format!("volume-nii-gz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let values: Vec<u8> = (0..60).map(|v| (v % 3) as u8).collect();
    let affine = [
        [1.0, 0.0, 0.0, -1.0],
        [0.0, 2.0, 0.0, -2.0],
        [0.0, 0.0, 3.0, -3.0],
    ];
    let raw = nifti1([3, 4, 5], &affine, &values);
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&raw).unwrap();
    let p = dir.join("m.nii.gz");
    std::fs::write(&p, gz.finish().unwrap()).unwrap();
    let m = read_label_map(&p).unwrap();
    assert_eq!(m.dims, [3, 4, 5]);
    assert_eq!(m.affine, affine);
    assert_eq!(
        m.values,
        values.iter().map(|&v| f64::from(v)).collect::<Vec<_>>()
    );
    // The same file cut short: the gzip stream ends early.
    let full = std::fs::read(&p).unwrap();
    std::fs::write(&p, &full[..full.len() / 2]).unwrap();
    let e = read_label_map(&p).unwrap_err().to_string();
    assert!(e.contains("m.nii.gz"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn nifti_error(b: &[u8]) -> String {
    nifti::parse_nifti(Path::new("bad.nii"), b)
        .unwrap_err()
        .to_string()
}

#[test]
fn malformed_nifti_is_refused_clearly() {
    let affine = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ];
    let good = nifti1([10, 10, 10], &affine, &[1u8; 1000]);
    assert!(nifti::parse_nifti(Path::new("ok.nii"), &good).is_ok());
    let e = nifti_error(&good[..352 + 999]);
    assert!(e.contains("truncated") && e.contains("1000 bytes"), "{e}");
    let e = nifti_error(&good[..200]);
    assert!(e.contains("truncated") && e.contains("348"), "{e}");
    let mut b = good.clone();
    b[0..4].copy_from_slice(&123i32.to_le_bytes());
    assert!(nifti_error(&b).contains("not a NIfTI file"));
    let mut b = good.clone();
    b[344..348].copy_from_slice(b"ni1\0");
    assert!(nifti_error(&b).contains(".hdr/.img"));
    let mut b = good.clone();
    b[40..42].copy_from_slice(&4i16.to_le_bytes());
    b[48..50].copy_from_slice(&2i16.to_le_bytes());
    assert!(nifti_error(&b).contains("one 3-D volume"));
    let mut b = good.clone();
    b[70..72].copy_from_slice(&128i16.to_le_bytes());
    assert!(nifti_error(&b).contains("datatype 128"));
    let mut b = good.clone();
    b[42..44].copy_from_slice(&(-5i16).to_le_bytes());
    assert!(nifti_error(&b).contains("not a positive size"));
    // A header that claims far more voxels than the file holds fails before allocating.
    let mut b = good.clone();
    for k in 0..3 {
        b[42 + 2 * k..44 + 2 * k].copy_from_slice(&30000i16.to_le_bytes());
    }
    assert!(nifti_error(&b).contains("truncated"));
}

fn no_data_file(p: &Path) -> Result<Vec<u8>, IoError> {
    Err(IoError::format(p, "no such data file in the test"))
}

#[test]
fn nrrd_lps_directions_become_ras_and_bad_headers_are_refused() {
    let header = "NRRD0004\n# a comment\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 3 4\nspace directions: (0,0.5,0) (-0.5,0,0) (0,0,2)\nspace origin: (10,20,30)\nencoding: raw\n\n";
    let mut b = header.as_bytes().to_vec();
    b.extend((0..24u8).collect::<Vec<_>>());
    let m = nrrd::parse_nrrd(Path::new("a.nrrd"), &b, &no_data_file).unwrap();
    assert_eq!(m.dims, [2, 3, 4]);
    assert_eq!(m.values[23], 23.0);
    // RAS = diag(−1, −1, 1) · (origin + Σ index_i · direction_i).
    let want = [
        [-0.0, 0.5, 0.0, -10.0],
        [-0.5, 0.0, 0.0, -20.0],
        [0.0, 0.0, 2.0, 30.0],
    ];
    assert_eq!(m.affine, want);
    // gzip encoding.
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&(0..24u8).collect::<Vec<_>>()).unwrap();
    let mut bz = header
        .replace("encoding: raw", "encoding: gzip")
        .into_bytes();
    let packed = gz.finish().unwrap();
    bz.extend(&packed);
    let mz = nrrd::parse_nrrd(Path::new("a.nrrd"), &bz, &no_data_file).unwrap();
    assert_eq!(mz.values, m.values);
    let err = |b: &[u8]| {
        nrrd::parse_nrrd(Path::new("bad.nrrd"), b, &no_data_file)
            .unwrap_err()
            .to_string()
    };
    assert!(err(&b[..b.len() - 1]).contains("truncated"));
    assert!(err(&bz[..bz.len() - 10]).contains("bad.nrrd"));
    assert!(err(b"PNG....").contains("not a NRRD file"));
    assert!(err(header.replace("sizes: 2 3 4\n", "").as_bytes()).contains("no 'sizes' field"));
    assert!(err(header.replace("dimension: 3", "dimension: 4").as_bytes()).contains("3-D"));
    assert!(err(header.replace("uint8", "quaternion").as_bytes()).contains("not supported"));
    assert!(err(header.replace("(10,20,30)", "(10,20)").as_bytes()).contains("space origin"));
    assert!(err(header
        .replace("encoding: raw", "encoding: bzip2")
        .as_bytes())
    .contains("bzip2"));
    // A detached header names its data file, read relative to the header's folder.
    let nhdr = header.replace("encoding: raw\n", "encoding: raw\ndata file: a.raw\n");
    let reader = |p: &Path| -> Result<Vec<u8>, IoError> {
        assert_eq!(p, Path::new("dir/a.raw"));
        Ok((0..24u8).collect())
    };
    let md = nrrd::parse_nrrd(Path::new("dir/a.nhdr"), nhdr.as_bytes(), &reader).unwrap();
    assert_eq!(md.values, m.values);
}

#[test]
fn metaimage_lps_geometry_becomes_ras_and_bad_headers_are_refused() {
    let header = "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 1 2 3\nElementSpacing = 0.5 0.5 2\nDimSize = 2 3 4\nElementType = MET_SHORT\nElementDataFile = LOCAL\n";
    let mut b = header.as_bytes().to_vec();
    for v in 0..24i16 {
        b.extend(v.to_le_bytes());
    }
    let m = metaimage::parse_metaimage(Path::new("a.mha"), &b, &no_data_file).unwrap();
    assert_eq!(m.dims, [2, 3, 4]);
    assert_eq!(m.values[5], 5.0);
    // Axis i is the i-th triple of TransformMatrix (ITK), scaled by the spacing, in LPS:
    // axis 0 = (0, 1, 0) · 0.5, axis 1 = (−1, 0, 0) · 0.5, axis 2 = (0, 0, 1) · 2.
    let want = [
        [-0.0, 0.5, -0.0, -1.0],
        [-0.5, -0.0, -0.0, -2.0],
        [0.0, 0.0, 2.0, 3.0],
    ];
    assert_eq!(m.affine, want);
    let err = |b: &[u8]| {
        metaimage::parse_metaimage(Path::new("bad.mha"), b, &no_data_file)
            .unwrap_err()
            .to_string()
    };
    assert!(err(&b[..b.len() - 1]).contains("truncated"));
    assert!(err(b"hello world").contains("not a MetaImage file"));
    assert!(err(header.replace("NDims = 3", "NDims = 2").as_bytes()).contains("3-D"));
    assert!(err(header.replace("MET_SHORT", "MET_FOO").as_bytes()).contains("MET_FOO"));
    assert!(err(header
        .replace("DimSize = 2 3 4", "DimSize = 2 x 4")
        .as_bytes())
    .contains("DimSize"));
    assert!(err(header.replace("LOCAL", "missing.raw").as_bytes()).contains("no such data file"));
}

#[test]
fn label_map_extensions() {
    for p in ["a.nii", "a.NII.GZ", "b/c.nrrd", "x.nhdr", "y.mha", "z.MHD"] {
        assert!(is_label_map_path(Path::new(p)), "{p}");
    }
    for p in ["a.obj", "a.gii", "a.nii.bak", "a.gz"] {
        assert!(!is_label_map_path(Path::new(p)), "{p}");
    }
    let e = read_label_map(Path::new("a.txt")).unwrap_err();
    assert!(matches!(e, IoError::UnsupportedExtension { .. }), "{e:?}");
}
