//! Files laid out by hand from their formats' specifications (`.npy`, NIfTI-1), for the suite
//! and the fuzz corpus's seeds, so that the readers are tested against bytes the library's own
//! writers did not make. Plain `std`: the `cargo fuzz` crate includes it too (through
//! `tests/fuzz/targets.rs`).
#![allow(dead_code)]

/// A single-file NIfTI-1 (`n+1`, uint8, little endian, 352-byte header) of `voxels` (x fastest)
/// over `dims`, with 1 mm voxels and the sform (`sform_code` 1) translation `origin`.
pub fn nifti_u8(dims: [usize; 3], origin: [f32; 3], voxels: &[u8]) -> Vec<u8> {
    assert_eq!(voxels.len(), dims.iter().product::<usize>());
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    let d = dims.map(|n| i16::try_from(n).unwrap());
    let dim: [i16; 8] = [3, d[0], d[1], d[2], 1, 1, 1, 1];
    for (k, d) in dim.iter().enumerate() {
        h[40 + 2 * k..42 + 2 * k].copy_from_slice(&d.to_le_bytes());
    }
    // datatype 2 (uint8), 8 bits per voxel, pixdim 1, vox_offset 352, sform_code 1.
    h[70..72].copy_from_slice(&2i16.to_le_bytes());
    h[72..74].copy_from_slice(&8i16.to_le_bytes());
    for k in 0..8 {
        h[76 + 4 * k..80 + 4 * k].copy_from_slice(&1f32.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[254..256].copy_from_slice(&1i16.to_le_bytes());
    // srow_x, srow_y, srow_z: the identity with the translation `origin`.
    for (r, &o_r) in origin.iter().enumerate() {
        for c in 0..4 {
            let x = if c == 3 {
                o_r
            } else {
                f32::from(u8::from(r == c))
            };
            let o = 280 + 16 * r + 4 * c;
            h[o..o + 4].copy_from_slice(&x.to_le_bytes());
        }
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend_from_slice(voxels);
    h
}

/// A `.npy` file (version 1.0) built by hand as NumPy writes it: the given descr, order and
/// shape text around `data`.
pub fn npy_bytes(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    // Pad so that the data start at a multiple of 64 bytes, newline-terminated (npy format 1.0).
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}
