//! Proximity thrust ratios other than the thesis' lambda: the method-of-images laws of
//! Cheeseman and Bennett (ground or ceiling) and the multirotor law of Sanchez-Cuevas et al.

/// Heights below this many rotor radii are clamped, where the laws stop being physical (the
/// Cheeseman-Bennett ratio diverges at h = r/4).
pub const MIN_HEIGHT_IN_RADII: f64 = 0.5;

/// The ratio never exceeds 1/this, however strong the law (bounded thrust at contact).
const MIN_DENOMINATOR: f64 = 0.2;

/// Cheeseman and Bennett (1955), method of images: T/T_inf = 1 / (1 - k (r / 4 h)^2), with h
/// the distance of the rotor plane to the surface (m), r the rotor radius (m) and k the strength
/// (k = 1 is the published law). Used for the ground and, with h the distance to the ceiling,
/// for a ceiling. h is clamped at r/2 and the ratio at 5.
pub fn image_ratio(h: f64, r: f64, k: f64) -> f64 {
    if !h.is_finite() || k == 0.0 {
        return 1.0;
    }
    let h = h.max(MIN_HEIGHT_IN_RADII * r);
    let x = r / (4.0 * h);
    1.0 / (1.0 - k * x * x).max(MIN_DENOMINATOR)
}

/// Sanchez-Cuevas, Heredia and Ollero (2017), eq. 4, for rotor i of any layout:
/// T/T_inf = 1 / (1 - (r/4h)^2 - sum_j (r^2/2) h / (d_j^2 + 4h^2)^(3/2) - 2 r^2 K_b h / (b^2 + 4h^2)^(3/2)).
/// `neighbour_distances_m` are the distances d_j from rotor i to every other rotor (for their
/// quadrotor: two at d and one at sqrt(2) d, which gives their r^2 h/(d^2+4h^2)^(3/2) +
/// (r^2/2) h/(2d^2+4h^2)^(3/2)); `diagonal_m` is b, twice the rotor's distance to the centre.
/// Same clamps as [`image_ratio`].
pub fn sanchez_cuevas_ratio(
    h: f64,
    r: f64,
    neighbour_distances_m: &[f64],
    diagonal_m: f64,
    body_lift: f64,
) -> f64 {
    if !h.is_finite() {
        return 1.0;
    }
    let h = h.max(MIN_HEIGHT_IN_RADII * r);
    let image = |d: f64| h / (d * d + 4.0 * h * h).powf(1.5);
    let x = r / (4.0 * h);
    let neighbours: f64 = neighbour_distances_m
        .iter()
        .map(|d| 0.5 * r * r * image(*d))
        .sum();
    let body = 2.0 * r * r * body_lift * image(diagonal_m);
    1.0 / (1.0 - x * x - neighbours - body).max(MIN_DENOMINATOR)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cheeseman_bennett_at_one_radius_is_sixteen_fifteenths() {
        // (r / 4r)^2 = 1/16 -> 1 / (15/16)
        assert!((image_ratio(0.1524, 0.1524, 1.0) - 16.0 / 15.0).abs() < 1e-15);
        // twice as high: 1 / (1 - 1/64) = 64/63
        assert!((image_ratio(0.3048, 0.1524, 1.0) - 64.0 / 63.0).abs() < 1e-15);
        // k scales the image term: 1 / (1 - 2/16) = 8/7
        assert!((image_ratio(0.1524, 0.1524, 2.0) - 8.0 / 7.0).abs() < 1e-15);
    }

    #[test]
    fn cheeseman_bennett_tends_to_one_far_away_and_does_not_blow_up_at_contact() {
        assert!((image_ratio(1e6, 0.15, 1.0) - 1.0).abs() < 1e-12);
        assert_eq!(image_ratio(f64::INFINITY, 0.15, 1.0), 1.0);
        // below r/2 the ratio stays at its value at r/2: 1 / (1 - 1/4) = 4/3
        assert!((image_ratio(0.0, 0.15, 1.0) - 4.0 / 3.0).abs() < 1e-15);
        assert!((image_ratio(0.01, 0.15, 1.0) - 4.0 / 3.0).abs() < 1e-15);
        assert!(image_ratio(0.0, 0.15, 100.0) <= 5.0);
    }

    #[test]
    fn cheeseman_bennett_is_monotone_in_height() {
        let mut last = f64::INFINITY;
        for k in 0..400 {
            let h = 0.05 + k as f64 * 0.01;
            let g = image_ratio(h, 0.15, 1.0);
            assert!(g <= last && g >= 1.0, "h = {h}");
            last = g;
        }
    }

    #[test]
    fn sanchez_cuevas_reproduces_eq_4_for_a_quadrotor_by_hand() {
        // PQUAD-like: r = 0.12, adjacent spacing d = 0.3, diagonal b = sqrt(2) d, K_b = 2, z = 0.24.
        let (r, d, kb, z) = (0.12f64, 0.3f64, 2.0, 0.24f64);
        let b = 2f64.sqrt() * d;
        let cube = |x: f64| x * x * x;
        let hand = 1.0
            / (1.0
                - (r / (4.0 * z)).powi(2)
                - r * r * z / cube((d * d + 4.0 * z * z).sqrt())
                - r * r / 2.0 * z / cube((2.0 * d * d + 4.0 * z * z).sqrt())
                - 2.0 * r * r * z * kb / cube((b * b + 4.0 * z * z).sqrt()));
        let got = sanchez_cuevas_ratio(z, r, &[d, d, b], b, kb);
        assert!((got - hand).abs() < 1e-14, "{got} vs {hand}");
        // and it exceeds the single-rotor law (fountain and neighbour images)
        assert!(got > image_ratio(z, r, 1.0));
    }

    #[test]
    fn sanchez_cuevas_reduces_to_cheeseman_bennett_without_neighbours_or_body_lift() {
        let r = 0.15;
        for h in [0.1, 0.2, 0.5] {
            let sc = sanchez_cuevas_ratio(h, r, &[], 1.0, 0.0);
            assert!((sc - image_ratio(h, r, 1.0)).abs() < 1e-15);
        }
    }
}
