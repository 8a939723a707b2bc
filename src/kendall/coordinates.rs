//! Procrustes coordinates: every member aligned onto a mean shape, in the input's units.
//!
//! Member `i`'s pre-shape `Qᵢ` is aligned onto the mean pre-shape `μ` by the orthogonal
//! Procrustes fit in `group` (`Q̂ᵢ = Ûᵢ Qᵢ`, [`super::aligned_preshape`]) and scaled back to a
//! size: with scale (`scale = true`, the shape of the member) every member to the members' mean
//! centroid size `s̄`, `yᵢ = s̄ Q̂ᵢ` (partial Procrustes: sizes made equal, not shrunk by
//! `cos ρ`); without (`scale = false`, its form) to its own centroid size `sᵢ`, `yᵢ = sᵢ Q̂ᵢ`,
//! i.e. the centred member rotated. The mean comes back at `s̄`, `s̄ μ`. These are the
//! "Procrustes coordinates" of geometric morphometrics (I. L. Dryden & K. V. Mardia,
//! *Statistical Shape Analysis*, 2nd ed. 2016, section 7.2) on which per-point tests run.

use super::align::{aligned_preshape, Group};
use super::KendallError;
use rayon::prelude::*;

/// What [`procrustes_coordinates`] returns: the members in Procrustes coordinates (`k`, each
/// `n by 3`) and the mean at the members' mean centroid size (`n by 3`).
pub(crate) type ProcrustesCoordinates = (Vec<Vec<[f64; 3]>>, Vec<[f64; 3]>);

/// The members `clouds` (`k`, each `n by 3`) in Procrustes coordinates around `mean` (`n by 3`,
/// any scale: its pre-shape is used), and the mean at the members' mean centroid size (module
/// docs). Errors: as [`super::aligned_preshape`] (`shape` 0 is the mean, 1 the member) for the
/// first member that fails; [`KendallError::NoShapes`].
pub fn procrustes_coordinates<S: AsRef<[[f64; 3]]> + Sync>(
    clouds: &[S],
    mean: &[[f64; 3]],
    group: Group,
    scale: bool,
) -> Result<ProcrustesCoordinates, KendallError> {
    if clouds.is_empty() {
        return Err(KendallError::NoShapes);
    }
    let fits: Vec<(Vec<[f64; 3]>, f64)> = clouds
        .par_iter()
        .map(|c| aligned_preshape(mean, c.as_ref(), group).map(|(q, a)| (q, a.q.size)))
        .collect::<Result<_, _>>()?;
    let bar = fits.iter().map(|f| f.1).sum::<f64>() / fits.len() as f64;
    let mu = super::preshape(mean)?;
    let points = fits
        .into_iter()
        .map(|(q, size)| {
            let s = if scale { bar } else { size };
            q.into_iter().map(|p| p.map(|x| x * s)).collect()
        })
        .collect();
    Ok((points, mu.into_iter().map(|p| p.map(|x| x * bar)).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_scaled_copies_come_back_onto_the_mean() {
        let k = crate::sphere::icosphere(1).unwrap();
        let base: Vec<[f64; 3]> = k
            .positions()
            .iter()
            .map(|p| [2.0 * p[0], p[1], 0.5 * p[2]])
            .collect();
        let (c, s) = (0.6f64, 0.8f64);
        let moved: Vec<[f64; 3]> = base
            .iter()
            .map(|p| {
                [
                    3.0 * (c * p[0] - s * p[1]) + 1.0,
                    3.0 * (s * p[0] + c * p[1]),
                    3.0 * p[2] - 2.0,
                ]
            })
            .collect();
        let (pts, mean) =
            procrustes_coordinates(&[base.clone(), moved], &base, Group::O3, true).unwrap();
        for (a, b) in pts[0].iter().zip(&pts[1]) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-12, "{a:?} {b:?}");
            }
        }
        // The base is its own mean: it comes back as the mean itself.
        for (a, b) in pts[0].iter().zip(&mean) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-12, "{a:?} {b:?}");
            }
        }
        // Mean size: sizes 1 and 3 of the base's average 2; the first member at scale 2.
        let base_size = crate::kendall::normalization(&base).unwrap().size;
        let m_size = crate::kendall::normalization(&mean).unwrap().size;
        assert!((m_size - 2.0 * base_size).abs() < 1e-12 * base_size);
        let (form, _) =
            procrustes_coordinates(std::slice::from_ref(&base), &base, Group::O3, false).unwrap();
        let f_size = crate::kendall::normalization(&form[0]).unwrap().size;
        assert!((f_size - base_size).abs() < 1e-12 * base_size);
    }
}
