//! The thesis proximity ratio lambda (eq. 3.4, 5.1-5.2, 5.8-5.9) with the deviations of
//! `docs/model.md`: true coverage fraction mu, d = h - r |sin phi| clamped at min_distance,
//! a C1 smoothstep taper between full_influence_height and cutoff_height; and the world of
//! box tops over a ground plane (`config/world.toml` schema).

use nalgebra::Vector3;

/// An axis-aligned box in W; only its top (z = center_z + size_z / 2) acts on the rotors.
#[derive(Clone, Debug)]
pub struct Surface {
    pub name: String,
    pub center_m: [f64; 3],
    pub size_m: [f64; 3],
}

impl Surface {
    pub fn top_z_m(&self) -> f64 {
        self.center_m[2] + self.size_m[2] / 2.0
    }
    /// Whether the point (x, y) lies over the box top.
    pub fn contains_xy(&self, x_m: f64, y_m: f64) -> bool {
        (x_m - self.center_m[0]).abs() <= self.size_m[0] / 2.0
            && (y_m - self.center_m[1]).abs() <= self.size_m[1] / 2.0
    }
}

/// A ground plane and box surfaces.
#[derive(Clone, Debug)]
pub struct World {
    pub ground_z_m: f64,
    pub surfaces: Vec<Surface>,
}

impl World {
    /// The `[world]` TOML (ground_z_m, [[world.surface]] name / center_m / size_m).
    pub fn to_toml(&self) -> String {
        let mut s = format!(
            "# Written by tests/truth (independent truth plant).\n[world]\nground_z_m = {:?}\n",
            self.ground_z_m
        );
        for b in &self.surfaces {
            s += &format!(
                "\n[[world.surface]]\nname = \"{}\"\ncenter_m = [{:?}, {:?}, {:?}]\nsize_m = [{:?}, {:?}, {:?}]\n",
                b.name,
                b.center_m[0],
                b.center_m[1],
                b.center_m[2],
                b.size_m[0],
                b.size_m[1],
                b.size_m[2]
            );
        }
        s
    }

    /// The surface below a hub: (surface top z, coverage mu). Each candidate's tilt-free
    /// strength mu * taper(h) / h is compared (docs/model.md item 13); the ground covers fully.
    pub fn surface_below(
        &self,
        hub_w: &Vector3<f64>,
        r_m: f64,
        taper: impl Fn(f64) -> f64,
    ) -> (f64, f64) {
        let score = |top: f64, mu: f64| {
            let h = hub_w.z - top;
            if h <= 0.0 || mu <= 0.0 {
                0.0
            } else {
                mu * taper(h) / h
            }
        };
        let mut best = (self.ground_z_m, 1.0);
        let mut best_score = score(self.ground_z_m, 1.0);
        for b in &self.surfaces {
            let top = b.top_z_m();
            if hub_w.z <= top {
                continue;
            }
            let mu = disk_rect_coverage(hub_w.x, hub_w.y, r_m, b);
            let sc = score(top, mu);
            if sc > best_score {
                best = (top, mu);
                best_score = sc;
            }
        }
        best
    }

    /// The top of whatever lies straight below the point (x, y): the highest box top below z
    /// whose footprint contains the point, else the ground. Used for `d_surface_i` and for the
    /// truth-only ground and ceiling laws.
    pub fn top_under_point(&self, p_w: &Vector3<f64>) -> f64 {
        self.surfaces
            .iter()
            .filter(|b| b.contains_xy(p_w.x, p_w.y) && b.top_z_m() < p_w.z)
            .map(|b| b.top_z_m())
            .fold(self.ground_z_m, f64::max)
    }
}

/// Fraction of a horizontal disk (centre (x, y), radius r) over the box top, by quadrature
/// over the disk: mu = (1 / (pi r^2)) * integral over the disk of 1[point in box] dA, written
/// as an integral over x of the covered part of the chord at x, with x = x_c + r sin(theta),
/// dx = r cos(theta) dtheta, midpoint rule in theta (smooth at the disk's rim) over the theta
/// range where x is on the box. The covered chord is the overlap of
/// [y_c - r cos(theta), y_c + r cos(theta)] with the box's y range. Exact 0 / 1 when the disk is clear of every edge.
pub fn disk_rect_coverage(x_m: f64, y_m: f64, r_m: f64, b: &Surface) -> f64 {
    let (hx, hy) = (b.size_m[0] / 2.0, b.size_m[1] / 2.0);
    let (dx, dy) = ((x_m - b.center_m[0]).abs(), (y_m - b.center_m[1]).abs());
    if dx <= hx - r_m && dy <= hy - r_m {
        return 1.0;
    }
    if dx >= hx + r_m || dy >= hy + r_m {
        return 0.0;
    }
    // The box's x range maps to a theta range (no jump in the integrand left inside it).
    let s_lo = ((b.center_m[0] - hx - x_m) / r_m).clamp(-1.0, 1.0);
    let s_hi = ((b.center_m[0] + hx - x_m) / r_m).clamp(-1.0, 1.0);
    let (th_lo, th_hi) = (s_lo.asin(), s_hi.asin());
    const N: usize = 256;
    let (y_lo, y_hi) = (b.center_m[1] - hy, b.center_m[1] + hy);
    let dtheta = (th_hi - th_lo) / N as f64;
    let mut sum = 0.0;
    for k in 0..N {
        let th = th_lo + (k as f64 + 0.5) * dtheta;
        let half = r_m * th.cos();
        let covered = ((y_m + half).min(y_hi) - (y_m - half).max(y_lo)).max(0.0);
        sum += covered * r_m * th.cos() * dtheta;
    }
    sum / (std::f64::consts::PI * r_m * r_m)
}

/// C1 smoothstep taper: 1 below h_full, 0 above h_cut, 3 s^2 - 2 s^3 fall in between
/// (docs/model.md item 12), with s = (h_cut - h) / (h_cut - h_full).
pub fn taper(h_m: f64, h_full_m: f64, h_cut_m: f64) -> f64 {
    if h_m <= h_full_m {
        1.0
    } else if h_m >= h_cut_m {
        0.0
    } else {
        let s = (h_cut_m - h_m) / (h_cut_m - h_full_m);
        s * s * (3.0 - 2.0 * s)
    }
}

/// Eq. 3.4 / 5.2 / 5.8: lambda = 1 + mu * taper(h) * r / (K1 d) * cos(phi)^(2 K1 - 1), with
/// phi the angle between the rotor axis and the surface normal (eq. 3.2) and
/// d = max(h - r |sin phi|, d_min) the distance of the disk's lowest point (eq. 5.9 corrected).
#[allow(clippy::too_many_arguments)]
pub fn lambda(
    h_m: f64,
    cos_phi: f64,
    mu: f64,
    r_m: f64,
    k1: f64,
    d_min_m: f64,
    h_full_m: f64,
    h_cut_m: f64,
) -> f64 {
    if h_m <= 0.0 || mu <= 0.0 || cos_phi <= 0.0 {
        return 1.0;
    }
    let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
    let d = (h_m - r_m * sin_phi).max(d_min_m);
    1.0 + mu * taper(h_m, h_full_m, h_cut_m) * r_m / (k1 * d) * cos_phi.powf(2.0 * k1 - 1.0)
}
