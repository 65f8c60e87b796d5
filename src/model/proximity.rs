//! The proximity (ground) effect of a tilted propeller over a horizontal surface.
//!
//! lambda = T_IPE / T_OPE = 1 + mu * taper(h) * r / (K1 d) * cos(phi)^(2 K1 - 1)   (3.4, 5.2, 5.8)
//!
//! * phi is the inclination of the rotor axis to the surface normal; for a level body it is |alpha|
//!   (eq. 3.2-3.3 applied to a horizontal surface).
//! * d = h - r sin(phi) is the distance from the surface to the lowest point of the disk (5.9),
//!   with h the height of the rotor centre; the thesis writes sin(alpha), which makes the law
//!   asymmetric in the tilt direction, while the lowest point of a disk tilted either way is
//!   r |sin alpha| lower. d is clamped at `min_distance_m` so lambda stays finite at contact.
//! * mu is the true fraction of the rotor disk over the surface (see [`disk_rect_coverage`]),
//!   replacing eq. 5.3-5.5, whose signs measure from the far edge.
//! * taper(h) fades the effect out between `full_influence_height_m` and `cutoff_height_m`, so that
//!   "out of reach" is well defined; below the first the thesis law is unchanged.

use super::Vec3;
use crate::config::ProximityConfig;

/// Smoothing of |a x n| near phi = 0, where sin|phi| has a kink (rad).
const SIN_EPS: f64 = 1e-4;

/// Parameters of the proximity law for one rotor size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProximityLaw {
    pub k1: f64,
    /// Rotor radius r, m.
    pub radius_m: f64,
    pub min_distance_m: f64,
    pub full_influence_height_m: f64,
    pub cutoff_height_m: f64,
    /// 2 K1 - 1, the exponent of cos(phi).
    exponent: i32,
}

impl ProximityLaw {
    pub fn new(c: &ProximityConfig, radius_m: f64) -> ProximityLaw {
        ProximityLaw {
            k1: c.k1,
            radius_m,
            min_distance_m: c.min_distance_m,
            full_influence_height_m: c.full_influence_height_m,
            cutoff_height_m: c.cutoff_height_m,
            exponent: (2.0 * c.k1 - 1.0).round() as i32,
        }
    }

    /// Exponent 2 K1 - 1 of cos(phi).
    fn exponent(&self) -> i32 {
        self.exponent
    }

    /// C1 smoothstep: 1 below full influence, 0 above the cutoff.
    pub fn taper(&self, h: f64) -> f64 {
        let (a, b) = (self.full_influence_height_m, self.cutoff_height_m);
        if h <= a {
            1.0
        } else if h >= b {
            0.0
        } else {
            let x = (h - a) / (b - a);
            1.0 - x * x * (3.0 - 2.0 * x)
        }
    }

    /// Weight of a surface at hub height `h` with coverage `mu`, ignoring tilt: used to pick the
    /// surface that dominates when several lie below a rotor.
    pub fn strength(&self, h: f64, mu: f64) -> f64 {
        if h <= 0.0 {
            return 0.0;
        }
        mu * self.taper(h) / h.max(self.min_distance_m)
    }

    /// (3.4)/(5.2)/(5.8) lambda for inclination cos(phi), sin(phi) >= 0, hub height h, coverage mu.
    #[inline]
    pub fn lambda(&self, cos_phi: f64, sin_phi: f64, h: f64, mu: f64) -> f64 {
        if h <= 0.0 || mu <= 0.0 || cos_phi <= 0.0 {
            return 1.0;
        }
        let d = (h - self.radius_m * sin_phi).max(self.min_distance_m);
        1.0 + mu * self.taper(h) * self.radius_m / (self.k1 * d) * pow_int(cos_phi, self.exponent())
    }

    /// lambda and d lambda / d alpha for a rotor whose axis in W is `axis_w` with
    /// derivative `daxis_w` with respect to its tilt, over a horizontal surface (normal +z).
    pub fn lambda_with_derivative(
        &self,
        axis_w: &Vec3,
        daxis_w: &Vec3,
        h: f64,
        mu: f64,
    ) -> (f64, f64) {
        let c = axis_w.z;
        if h <= 0.0 || mu <= 0.0 || c <= 0.0 {
            return (1.0, 0.0);
        }
        let horiz = (axis_w.x * axis_w.x + axis_w.y * axis_w.y + SIN_EPS * SIN_EPS).sqrt();
        let s = horiz - SIN_EPS;
        let dc = daxis_w.z;
        let ds = (axis_w.x * daxis_w.x + axis_w.y * daxis_w.y) / horiz;
        let raw_d = h - self.radius_m * s;
        let (d, dd) = if raw_d > self.min_distance_m {
            (raw_d, -self.radius_m * ds)
        } else {
            (self.min_distance_m, 0.0)
        };
        let n = self.exponent();
        let k = mu * self.taper(h) * self.radius_m / self.k1;
        let cn = pow_int(c, n);
        let lambda = 1.0 + k * cn / d;
        let dlambda = k * (n as f64 * pow_int(c, n - 1) * dc / d - cn * dd / (d * d));
        (lambda, dlambda)
    }

    /// (5.10) lambda_max(h): the largest lambda any inclination reaches at hub height h.
    /// The thesis writes an integral of a max; what is meant (and used in 5.7) is the maximum over
    /// phi in [0, pi/2]. With s = sin(phi), d lambda / d phi = 0 gives
    /// (N-1) r s^2 - N h s + r = 0 (N = 2 K1 - 1), whose smaller root is the interior maximum; at
    /// h = r it is s = 1/(N-1), phi = 3.18 deg for K1 = 10. When the clamp of d is active the
    /// maximum sits where d reaches the clamp.
    pub fn lambda_max(&self, h: f64, mu: f64) -> f64 {
        let r = self.radius_m;
        let n = self.exponent() as f64;
        let mut candidates = [0.0, f64::NAN, f64::NAN];
        let disc = n * n * h * h - 4.0 * (n - 1.0) * r * r;
        if disc >= 0.0 {
            candidates[1] = (n * h - disc.sqrt()) / (2.0 * (n - 1.0) * r);
        }
        candidates[2] = (h - self.min_distance_m) / r;
        candidates
            .iter()
            .filter(|s| s.is_finite() && (0.0..1.0).contains(*s))
            .map(|s| self.lambda((1.0 - s * s).sqrt(), *s, h, mu))
            .fold(1.0, f64::max)
    }
}

/// x^n for n >= 0 by repeated squaring (the exponent 2 K1 - 1 is only known at run time, and
/// `powi` then falls back to a slow library loop).
fn pow_int(x: f64, n: i32) -> f64 {
    // The thesis K1 = 10 (n = 19 and n - 1 = 18) spelled out: the same products in the same
    // order as the loop below (1.0 * x is exact), without its branches. The plant evaluates this
    // for every rotor in every RK4 stage.
    match n {
        18 | 19 => {
            let x2 = x * x;
            let x4 = x2 * x2;
            let x8 = x4 * x4;
            let x16 = x8 * x8;
            return if n == 19 { x * x2 * x16 } else { x2 * x16 };
        }
        _ => {}
    }
    let (mut base, mut e, mut acc) = (x, n.max(0) as u32, 1.0);
    while e > 0 {
        if e & 1 == 1 {
            acc *= base;
        }
        base *= base;
        e >>= 1;
    }
    acc
}

/// (5.7) Omega_rest(d) = m g / (n c_f lambda_max(d)) = Omega_rest / lambda_max.
pub fn omega_rest_near_surface(omega_rest_free: f64, lambda_max: f64) -> f64 {
    omega_rest_free / lambda_max
}

/// Fraction mu of a disk (centre (cx, cy), radius r) that lies over the rectangle
/// [x0, x1] x [y0, y1]: the exact area of intersection over pi r^2. Replaces eq. 5.3-5.5.
pub fn disk_rect_coverage(cx: f64, cy: f64, r: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let (ax0, ax1, ay0, ay1) = (x0 - cx, x1 - cx, y0 - cy, y1 - cy);
    if ax0 >= r || ax1 <= -r || ay0 >= r || ay1 <= -r {
        return 0.0;
    }
    if ax0 <= -r && ax1 >= r && ay0 <= -r && ay1 >= r {
        return 1.0; // the disk lies inside: the common case, without any transcendental call
    }
    let area = corner_area(ax1, ay1, r) - corner_area(ax0, ay1, r) - corner_area(ax1, ay0, r)
        + corner_area(ax0, ay0, r);
    (area / (std::f64::consts::PI * r * r)).clamp(0.0, 1.0)
}

/// Area of the disk of radius r at the origin with X <= x and Y <= y.
fn corner_area(x: f64, y: f64, r: f64) -> f64 {
    let xe = x.clamp(-r, r);
    // S(X) = integral of sqrt(r^2 - X^2) dX
    let s_int = |t: f64| {
        0.5 * (t * (r * r - t * t).max(0.0).sqrt() + r * r * (t / r).clamp(-1.0, 1.0).asin())
    };
    let half_chord = |a: f64, b: f64| s_int(b) - s_int(a); // integral of s over [a, b]
    if y >= r {
        return 2.0 * half_chord(-r, xe);
    }
    if y <= -r {
        return 0.0;
    }
    let c = (r * r - y * y).sqrt();
    let mut area = 0.0;
    // Outer strips |X| >= c, where the chord is shorter than |y|: all of it (y > 0) or none (y < 0).
    for (a, b) in [(-r, -c), (c, r)] {
        let b = b.min(xe);
        if b > a && y > 0.0 {
            area += 2.0 * half_chord(a, b);
        }
    }
    // Inner strip |X| < c: from -s up to y.
    let b = c.min(xe);
    if b > -c {
        area += y * (b + c) + half_chord(-c, b);
    }
    area
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;

    fn law() -> ProximityLaw {
        let v = default_config().unwrap().vehicle;
        ProximityLaw::new(&v.proximity, v.rotor_radius_m())
    }

    #[test]
    fn lambda_is_1_1_at_one_radius_level_k1_10() {
        let l = law();
        let r = l.radius_m;
        assert!((l.lambda(1.0, 0.0, r, 1.0) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn lambda_at_hand_points() {
        let l = law();
        let r = l.radius_m;
        // Twice as high: 1 + 1/20.
        assert!((l.lambda(1.0, 0.0, 2.0 * r, 1.0) - 1.05).abs() < 1e-12);
        // Tilted 10 deg at h = r: d = r (1 - sin 10), lambda = 1 + cos^19(10)/(10 (1 - sin 10)).
        let a = 10f64.to_radians();
        let hand = 1.0 + a.cos().powi(19) / (10.0 * (1.0 - a.sin()));
        assert!((l.lambda(a.cos(), a.sin(), r, 1.0) - hand).abs() < 1e-12);
        // Half covered: half the increase.
        assert!((l.lambda(1.0, 0.0, r, 0.5) - 1.05).abs() < 1e-12);
        // Out of reach.
        assert_eq!(l.lambda(1.0, 0.0, 2.0, 1.0), 1.0);
    }

    #[test]
    fn lambda_max_at_one_radius_is_at_3_18_degrees() {
        // sin(phi*) = 1/(N-1) = 1/18 at h = r.
        let l = law();
        let r = l.radius_m;
        let s: f64 = 1.0 / 18.0;
        let hand = 1.0 + (1.0 - s * s).sqrt().powi(19) / (10.0 * (1.0 - s));
        assert!((l.lambda_max(r, 1.0) - hand).abs() < 1e-12);
        // and it beats a fine grid search
        for h in [0.03, 0.05, 0.1, r, 0.3, 0.6] {
            let grid = (0..20000)
                .map(|k| k as f64 * 1.5 / 20000.0)
                .map(|p: f64| l.lambda(p.cos(), p.sin(), h, 1.0))
                .fold(1.0, f64::max);
            let lm = l.lambda_max(h, 1.0);
            assert!(
                lm >= grid - 1e-9 && lm - grid < 1e-5,
                "h={h}: {lm} vs {grid}"
            );
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let l = law();
        let g = crate::model::Geometry::from_config(&default_config().unwrap().vehicle);
        let r = nalgebra::Rotation3::from_euler_angles(0.05, -0.03, 0.4);
        for alpha in [-0.3, -0.05, 0.02, 0.2] {
            for i in 0..6 {
                let ax = |a: f64| r * g.rotor_axis_b(i, a);
                let (_, d) = l.lambda_with_derivative(
                    &ax(alpha),
                    &(r * g.rotor_axis_b_dalpha(i, alpha)),
                    0.15,
                    0.8,
                );
                let h = 1e-6;
                let z = Vec3::zeros();
                let fd = (l.lambda_with_derivative(&ax(alpha + h), &z, 0.15, 0.8).0
                    - l.lambda_with_derivative(&ax(alpha - h), &z, 0.15, 0.8).0)
                    / (2.0 * h);
                assert!(
                    (fd - d).abs() < 1e-5,
                    "alpha {alpha} rotor {i}: {fd} vs {d}"
                );
            }
        }
    }

    #[test]
    fn pow_int_fast_paths_have_the_bits_of_the_loop() {
        fn by_loop(x: f64, n: u32) -> f64 {
            let (mut base, mut e, mut acc) = (x, n, 1.0);
            while e > 0 {
                if e & 1 == 1 {
                    acc *= base;
                }
                base *= base;
                e >>= 1;
            }
            acc
        }
        for x in [
            0.9999,
            0.987_654_321,
            0.5,
            -0.75,
            0.0,
            -0.0,
            1.0,
            1.0 + 1e-12,
        ] {
            for n in [18, 19] {
                assert_eq!(
                    pow_int(x, n).to_bits(),
                    by_loop(x, n as u32).to_bits(),
                    "{x}^{n}"
                );
            }
        }
    }

    #[test]
    fn taper_is_c1_and_bounded() {
        let l = law();
        assert_eq!(l.taper(0.5), 1.0);
        assert_eq!(l.taper(2.0), 0.0);
        let mid = 0.5 * (l.full_influence_height_m + l.cutoff_height_m);
        assert!((l.taper(mid) - 0.5).abs() < 1e-12);
        let e = 1e-7;
        let a = l.full_influence_height_m;
        assert!(((l.taper(a + e) - l.taper(a)) / e).abs() < 1e-5);
    }

    #[test]
    fn coverage_at_known_points() {
        let r = 0.1524;
        // far away, fully inside, half through the centre, a quarter at a corner
        assert_eq!(disk_rect_coverage(0.0, 0.0, r, 2.0, 6.0, -2.0, 2.0), 0.0);
        assert!((disk_rect_coverage(4.0, 0.0, r, 2.0, 6.0, -2.0, 2.0) - 1.0).abs() < 1e-12);
        assert!((disk_rect_coverage(2.0, 0.0, r, 2.0, 6.0, -2.0, 2.0) - 0.5).abs() < 1e-12);
        assert!((disk_rect_coverage(2.0, 2.0, r, 2.0, 6.0, -2.0, 2.0) - 0.25).abs() < 1e-12);
        // circular segment: edge at distance a from the centre covers (t - sin t)/(2 pi),
        // cos(t/2) = a / r
        let a = 0.0548;
        let t = 2.0 * (a / r).acos();
        let seg = (t - t.sin()) / (2.0 * std::f64::consts::PI);
        assert!((disk_rect_coverage(2.0 - a, 0.0, r, 2.0, 6.0, -2.0, 2.0) - seg).abs() < 1e-12);
    }

    #[test]
    fn thesis_coverage_formula_is_wrong_where_ours_is_right() {
        // Eq. 5.3-5.5 at a disk centred 4 m inside a 4 m long surface (x_s = 4, l = 4):
        // d_x = x - x_s - l/2 - r < 0 -> mu = 0, although the disk is fully over the surface.
        let (r, x, xs, l) = (0.1524, 4.0, 4.0, 4.0);
        let dx_thesis: f64 = x - xs - l / 2.0 - r;
        assert!(dx_thesis < 0.0);
        assert_eq!(disk_rect_coverage(x, 0.0, r, 2.0, 6.0, -2.0, 2.0), 1.0);
    }
}
