//! Triangle rasterization by edge functions with the top-left fill rule.
//!
//! Screen coordinates are in samples, x to the right, y downwards, sample (i, j) centred at
//! (i + ½, j + ½). Vertices are snapped to 1/[`SUBPIXEL`] of a sample and the edge functions
//! are evaluated exactly in i64, so that two triangles sharing an edge never both cover, nor
//! both miss, a sample on it: with floating-point edge functions the two evaluations of a
//! shared edge (once per direction) need not be exact negatives of each other.

/// Sub-sample resolution of snapped vertex coordinates (8 bits, as in common GPUs).
pub(crate) const SUBPIXEL: i64 = 256;

/// Snapped coordinates are clamped to ±this many samples so that edge products fit in i64.
const LIMIT: f64 = (1u64 << 22) as f64;

/// A covered sample: its position, the barycentric weights of the three vertices (summing to
/// 1), and its distance in samples to each edge (edge k is the one opposite vertex k).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fragment {
    /// Sample column.
    pub x: u32,
    /// Sample row (from the top).
    pub y: u32,
    /// Barycentric weights of the triangle's vertices, in the order given.
    pub bary: [f64; 3],
    /// Distance to the edge opposite each vertex, in samples.
    pub edge_dist: [f64; 3],
}

/// Calls `f` for every sample centre of the `width × height` grid covered by the triangle
/// `v` (screen positions, any orientation; degenerate triangles cover nothing). A centre on an
/// edge is covered only if the edge is a top edge (horizontal, interior below) or a left edge
/// (interior to its right).
pub(crate) fn rasterize(v: [[f64; 2]; 3], width: u32, height: u32, mut f: impl FnMut(Fragment)) {
    if v.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return;
    }
    let snap = |x: f64| (x.clamp(-LIMIT, LIMIT) * SUBPIXEL as f64).round() as i64;
    let mut p: [[i64; 2]; 3] = v.map(|q| [snap(q[0]), snap(q[1])]);
    let cross = |a: [i64; 2], b: [i64; 2], c: [i64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut order = [0usize, 1, 2];
    let mut area = cross(p[0], p[1], p[2]);
    if area == 0 {
        return;
    }
    if area < 0 {
        p.swap(1, 2);
        order.swap(1, 2);
        area = -area;
    }
    // Edge k runs from vertex k+1 to vertex k+2 (opposite vertex k); interior where w_k > 0.
    let edges: [([i64; 2], [i64; 2]); 3] = [(p[1], p[2]), (p[2], p[0]), (p[0], p[1])];
    let bias: [i64; 3] = edges.map(|(s, t)| {
        let (ex, ey) = (t[0] - s[0], t[1] - s[1]);
        // Top-left edges include w = 0; others need w ≥ 1 (exact integers).
        if (ey == 0 && ex > 0) || ey < 0 {
            0
        } else {
            1
        }
    });
    let len: [f64; 3] = edges.map(|(s, t)| ((t[0] - s[0]) as f64).hypot((t[1] - s[1]) as f64));
    let lo_x = p.iter().map(|q| q[0]).min().unwrap_or(0);
    let hi_x = p.iter().map(|q| q[0]).max().unwrap_or(0);
    let lo_y = p.iter().map(|q| q[1]).min().unwrap_or(0);
    let hi_y = p.iter().map(|q| q[1]).max().unwrap_or(0);
    // Sample i is centred at (2i + 1)·S/2 in snapped units.
    let first = |lo: i64| ((lo - SUBPIXEL / 2).div_euclid(SUBPIXEL)).max(0);
    let last = |hi: i64, n: u32| ((hi - SUBPIXEL / 2).div_euclid(SUBPIXEL)).min(i64::from(n) - 1);
    let (x0, x1) = (first(lo_x), last(hi_x, width));
    let (y0, y1) = (first(lo_y), last(hi_y, height));
    let inv = 1.0 / area as f64;
    for y in y0..=y1 {
        let cy = y * SUBPIXEL + SUBPIXEL / 2;
        for x in x0..=x1 {
            let c = [x * SUBPIXEL + SUBPIXEL / 2, cy];
            let w = [0, 1, 2].map(|k| cross(edges[k].0, edges[k].1, c));
            if (0..3).all(|k| w[k] >= bias[k]) {
                let mut bary = [0.0; 3];
                let mut edge_dist = [0.0; 3];
                for k in 0..3 {
                    bary[order[k]] = w[k] as f64 * inv;
                    edge_dist[order[k]] = w[k] as f64 / (len[k] * SUBPIXEL as f64);
                }
                f(Fragment {
                    x: x as u32,
                    y: y as u32,
                    bary,
                    edge_dist,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coverage(tris: &[[[f64; 2]; 3]], w: u32, h: u32) -> Vec<u32> {
        let mut c = vec![0u32; (w * h) as usize];
        for t in tris {
            rasterize(*t, w, h, |fr| c[(fr.y * w + fr.x) as usize] += 1);
        }
        c
    }

    #[test]
    fn shared_edges_through_sample_centres_are_covered_once() {
        // A square [0.5, 6.5]² split along its diagonal, whose edges all run through sample
        // centres, plus a fan around an interior centre with edges along rows and columns.
        let (a, b, c, d) = ([0.5, 0.5], [6.5, 0.5], [6.5, 6.5], [0.5, 6.5]);
        let cov = coverage(&[[a, b, c], [a, c, d]], 8, 8);
        assert!(cov.iter().all(|&n| n <= 1));
        // Top-left rule: of the 7 × 7 centres on or in the closed square, the top row and left
        // column are included, the bottom row and right column are not: 6 × 6.
        assert_eq!(cov.iter().sum::<u32>(), 36);
        let o = [3.5, 3.5];
        let ring = [
            [0.5, 0.5],
            [3.5, 0.5],
            [6.5, 0.5],
            [6.5, 3.5],
            [6.5, 6.5],
            [3.5, 6.5],
            [0.5, 6.5],
            [0.5, 3.5],
        ];
        let fan: Vec<_> = (0..8).map(|k| [o, ring[k], ring[(k + 1) % 8]]).collect();
        let cov2 = coverage(&fan, 8, 8);
        assert_eq!(
            cov2, cov,
            "a different triangulation of the same square covers the same samples once"
        );
        // Orientation does not matter.
        let cov3 = coverage(&[[a, c, b], [a, d, c]], 8, 8);
        assert_eq!(cov3, cov);
    }

    #[test]
    fn barycentrics_and_edge_distances() {
        let t = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let mut n = 0;
        rasterize(t, 16, 16, |fr| {
            n += 1;
            let s: f64 = fr.bary.iter().sum();
            assert!((s - 1.0).abs() < 1e-12);
            let (px, py) = (f64::from(fr.x) + 0.5, f64::from(fr.y) + 0.5);
            assert!(
                (fr.bary[1] - px / 10.0).abs() < 1e-12 && (fr.bary[2] - py / 10.0).abs() < 1e-12
            );
            assert!((fr.edge_dist[2] - py).abs() < 1e-12 && (fr.edge_dist[1] - px).abs() < 1e-12);
        });
        // 50 square samples of area, ±the diagonal: centres with i + j + 1 < 10 → 45.
        assert_eq!(n, 45);
        rasterize([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], 4, 4, |_| {
            panic!("degenerate")
        });
    }
}
