//! Point clouds generated for the Kendall tests and benchmarks (also included by
//! `benches/kendall.rs` through `#[path]`): Fibonacci-sphere points and a random quadratic
//! displacement field.

/// `n` points spread evenly over the unit sphere along the Fibonacci spiral: point `i` at height
/// z = 1 − 2(i + ½)/n and longitude (i + ½)·π(3 − √5).
pub fn fibonacci_sphere(n: usize) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * (i as f64 + 0.5);
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}

/// `b` displaced by the quadratic field with coefficients `coef` (27 numbers, 9 per output
/// coordinate c): b_c + Σ_k coef[9c + k]·f_k(b) over the monomials f = (x, y, z, x², y², z², xy,
/// yz, zx).
pub fn add_quadratic_field(b: [f64; 3], coef: &[f64]) -> [f64; 3] {
    let f = [
        b[0],
        b[1],
        b[2],
        b[0] * b[0],
        b[1] * b[1],
        b[2] * b[2],
        b[0] * b[1],
        b[1] * b[2],
        b[2] * b[0],
    ];
    let mut out = b;
    for (c, o) in out.iter_mut().enumerate() {
        for (k, fk) in f.iter().enumerate() {
            *o += coef[9 * c + k] * fk;
        }
    }
    out
}
