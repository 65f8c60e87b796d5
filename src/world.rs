//! The environment: a ground plane and axis-aligned boxes whose tops interact with the rotors
//! (proximity effect) and the feet (contact). Sides of boxes are not modelled.

use crate::config::WorldConfig;
use crate::model::Vec3;
use crate::model::proximity::{ProximityLaw, disk_rect_coverage};

/// The top face of a box: a horizontal rectangle at height `top_z`.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub name: String,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub top_z: f64,
}

impl Surface {
    pub fn contains_xy(&self, x: f64, y: f64) -> bool {
        (self.x.0..=self.x.1).contains(&x) && (self.y.0..=self.y.1).contains(&y)
    }
}

/// The proximity state of one rotor: the thesis thrust ratio and the hub height above the
/// surface that dominates it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorProximity {
    /// lambda_i of eq. 5.1 (1 out of reach).
    pub lambda: f64,
    /// Hub height above the surface below, m.
    pub height_m: f64,
}

/// What lies below one rotor: the surface that dominates its proximity effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceBelow {
    /// Top of the surface, m (z in W).
    pub top_z: f64,
    /// Fraction of the rotor disk over it, mu in [0, 1].
    pub coverage: f64,
    /// Index into [`World::surfaces`], or `None` for the ground plane.
    pub surface: Option<usize>,
}

impl SurfaceBelow {
    /// Height of a hub at `hub_z` (W) above this surface, m.
    pub fn height(&self, hub_z: f64) -> f64 {
        hub_z - self.top_z
    }

    /// (3.4, 5.2, 5.8) lambda of a rotor whose hub is at height `hub_z` (W) with its axis at
    /// `cos_phi` = (R a_i)_z to the surface normal; sin(phi) follows since the axis is a unit
    /// vector. The one place where a rotor's pose over a surface becomes lambda: the plant,
    /// the controller's model and identification all call it.
    pub fn proximity(&self, law: &ProximityLaw, hub_z: f64, cos_phi: f64) -> RotorProximity {
        let h = self.height(hub_z);
        let lambda = if h < law.cutoff_height_m {
            let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
            law.lambda(cos_phi, sin_phi, h, self.coverage)
        } else {
            1.0
        };
        RotorProximity {
            lambda,
            height_m: h,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct World {
    pub ground_z: f64,
    pub surfaces: Vec<Surface>,
}

impl World {
    pub fn from_config(c: &WorldConfig) -> World {
        World {
            ground_z: c.ground_z_m,
            surfaces: c
                .surfaces
                .iter()
                .map(|s| Surface {
                    name: s.name.clone(),
                    x: (
                        s.center_m[0] - s.size_m[0] / 2.0,
                        s.center_m[0] + s.size_m[0] / 2.0,
                    ),
                    y: (
                        s.center_m[1] - s.size_m[1] / 2.0,
                        s.center_m[1] + s.size_m[1] / 2.0,
                    ),
                    top_z: s.center_m[2] + s.size_m[2] / 2.0,
                })
                .collect(),
        }
    }

    /// The surface below a rotor centred at `hub_w` with radius `r` that gives the strongest
    /// proximity effect (the ground counts as fully covering).
    pub fn surface_below(&self, hub_w: &Vec3, r: f64, law: &ProximityLaw) -> SurfaceBelow {
        let mut best = SurfaceBelow {
            top_z: self.ground_z,
            coverage: 1.0,
            surface: None,
        };
        // The ground's strength is only needed once a surface covers part of the disk.
        let mut best_strength = None;
        for (i, s) in self.surfaces.iter().enumerate() {
            if s.top_z >= hub_w.z {
                continue;
            }
            let mu = disk_rect_coverage(hub_w.x, hub_w.y, r, s.x.0, s.x.1, s.y.0, s.y.1);
            if mu <= 0.0 {
                continue;
            }
            let strength = law.strength(hub_w.z - s.top_z, mu);
            let to_beat =
                *best_strength.get_or_insert_with(|| law.strength(hub_w.z - self.ground_z, 1.0));
            if strength > to_beat {
                best = SurfaceBelow {
                    top_z: s.top_z,
                    coverage: mu,
                    surface: Some(i),
                };
                best_strength = Some(strength);
            }
        }
        best
    }

    /// The proximity state of a rotor with hub `hub_w` and unit axis `axis_w` (both in W).
    pub fn rotor_proximity(
        &self,
        law: &ProximityLaw,
        hub_w: &Vec3,
        axis_w: &Vec3,
    ) -> RotorProximity {
        self.surface_below(hub_w, law.radius_m, law)
            .proximity(law, hub_w.z, axis_w.z)
    }

    /// Height of whatever the vehicle would stand on at (x, y) with its feet at `feet_z`: the
    /// highest top under (x, y) that is not above the feet (a 5 cm step is climbed), or the ground.
    pub fn support_height(&self, x: f64, y: f64, feet_z: f64) -> f64 {
        self.surfaces
            .iter()
            .filter(|s| s.contains_xy(x, y) && s.top_z <= feet_z + 0.05)
            .map(|s| s.top_z)
            .fold(self.ground_z, f64::max)
    }

    /// Vertical distance from `p_w` down to the first surface or the ground, m.
    pub fn distance_below(&self, p_w: &Vec3) -> f64 {
        let top = self
            .surfaces
            .iter()
            .filter(|s| s.contains_xy(p_w.x, p_w.y) && s.top_z <= p_w.z)
            .map(|s| s.top_z)
            .fold(self.ground_z, f64::max);
        p_w.z - top
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;

    #[test]
    fn table_dominates_over_far_ground_and_ground_wins_beside_it() {
        let c = default_config().unwrap();
        let w = World::from_config(&c.world);
        let law = ProximityLaw::new(&c.vehicle.proximity, c.vehicle.rotor_radius_m());
        let over = w.surface_below(&Vec3::new(4.0, 0.0, 0.9), 0.1524, &law);
        assert_eq!(over.surface, Some(0));
        assert!((over.top_z - 0.75).abs() < 1e-12);
        let beside = w.surface_below(&Vec3::new(0.0, 0.0, 0.9), 0.1524, &law);
        assert_eq!(beside.surface, None);
        assert_eq!(w.support_height(4.0, 0.0, 0.76), 0.75);
        assert_eq!(w.support_height(4.0, 0.0, 0.3), 0.0);
        assert!((w.distance_below(&Vec3::new(4.0, 0.0, 1.0)) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn rotor_proximity_at_hand_points() {
        let c = default_config().unwrap();
        let w = World::from_config(&c.world);
        let law = ProximityLaw::new(&c.vehicle.proximity, c.vehicle.rotor_radius_m());
        let r = law.radius_m;
        let up = Vec3::z();
        // level rotor one radius over the table (fully covered): 1 + r / (K1 r) = 1.1
        let p = w.rotor_proximity(&law, &Vec3::new(4.0, 0.0, 0.75 + r), &up);
        assert!((p.lambda - 1.1).abs() < 1e-12 && (p.height_m - r).abs() < 1e-12);
        // hub over the table's edge x = 2: half the disk covered, half the increase
        let p = w.rotor_proximity(&law, &Vec3::new(2.0, 0.0, 0.75 + r), &up);
        assert!((p.lambda - 1.05).abs() < 1e-9, "{}", p.lambda);
        // beside the table, 3 m up: out of reach
        let p = w.rotor_proximity(&law, &Vec3::new(0.0, 0.0, 3.0), &up);
        assert_eq!(p.lambda, 1.0);
        assert!((p.height_m - 3.0).abs() < 1e-12);
    }
}
