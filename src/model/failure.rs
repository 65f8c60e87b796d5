//! Can the vehicle still hover with some rotors stopped?
//!
//! Roll and pitch torque about the CoM come only from the vertical thrust components at the
//! rotor positions (a tilted rotor's sideways force acts in the rotor plane and makes yaw
//! torque, which the tilts balance at a cos(alpha) cost of ~1e-6 here). So hovering needs vertical
//! thrusts v_i in [0, v_max] on the working rotors with sum v_i = m g and sum v_i (x_i, y_i) = 0.
//! [`max_balanced_thrust`] is the largest sum with zero roll and pitch torque; the vehicle can hover
//! only if it reaches m g. A necessary condition: it ignores yaw and actuator rates.

use super::Vec3;

/// The largest total vertical thrust, N, that the working rotors (`working[i]`) at `rotor_pos_b`
/// (body frame, relative to the CoM) can give with zero roll and pitch torque, each at most
/// `thrust_max_n`.
///
/// A linear programme in the v_i with two equality constraints: an optimum lies on a vertex,
/// where every v_i but at most two sits on a bound. With n <= 8 rotors, enumerating the vertices
/// (choice of the <= 2 free rotors, bounds of the rest) is exact and cheap (496 for n = 6).
pub fn max_balanced_thrust(rotor_pos_b: &[Vec3], thrust_max_n: f64, working: &[bool]) -> f64 {
    let idx: Vec<usize> = (0..rotor_pos_b.len())
        .filter(|&i| working.get(i).copied().unwrap_or(false))
        .collect();
    let k = idx.len();
    // 2^k bound choices: beyond 16 rotors this would be slow, and no such vehicle is configured.
    if k == 0 || k > 16 || thrust_max_n.is_nan() || thrust_max_n <= 0.0 {
        return 0.0;
    }
    let scale = rotor_pos_b
        .iter()
        .map(|p| p.xy().norm())
        .fold(1e-9, f64::max);
    let tol = 1e-9 * scale * thrust_max_n * k as f64;
    let mut best: f64 = 0.0;
    let pos = |j: usize| rotor_pos_b[idx[j]];
    let free_sets = (0..k)
        .map(|a| vec![a])
        .chain((0..k).flat_map(|a| (a + 1..k).map(move |b| vec![a, b])))
        .chain(std::iter::once(Vec::new()));
    for free in free_sets {
        let bound: Vec<usize> = (0..k).filter(|j| !free.contains(j)).collect();
        for mask in 0u32..(1 << bound.len()) {
            let mut v = vec![0.0; k];
            for (bit, &j) in bound.iter().enumerate() {
                if mask & (1 << bit) != 0 {
                    v[j] = thrust_max_n;
                }
            }
            // Torque of the bound rotors, to be cancelled by the free ones.
            let (mut mx, mut my) = (0.0, 0.0);
            for &j in &bound {
                mx += v[j] * pos(j).x;
                my += v[j] * pos(j).y;
            }
            if !solve_free(&free, &mut v, &pos, -mx, -my, thrust_max_n, tol) {
                continue;
            }
            best = best.max(v.iter().sum());
        }
    }
    best
}

/// Sets the free rotors' thrusts so that their moment is (mx, my); false if that needs a thrust
/// outside [0, max] or cannot be done.
fn solve_free(
    free: &[usize],
    v: &mut [f64],
    pos: &impl Fn(usize) -> Vec3,
    mx: f64,
    my: f64,
    max: f64,
    tol: f64,
) -> bool {
    let eps = 1e-9 * max;
    let in_range = |x: f64| x >= -eps && x <= max + eps;
    match *free {
        [] => mx.abs() <= tol && my.abs() <= tol,
        [a] => {
            let p = pos(a);
            let n2 = p.x * p.x + p.y * p.y;
            if n2 == 0.0 {
                return mx.abs() <= tol && my.abs() <= tol;
            }
            let x = (mx * p.x + my * p.y) / n2;
            if (x * p.x - mx).abs() > tol || (x * p.y - my).abs() > tol || !in_range(x) {
                return false;
            }
            v[a] = x.clamp(0.0, max);
            true
        }
        [a, b] => {
            let (pa, pb) = (pos(a), pos(b));
            let det = pa.x * pb.y - pb.x * pa.y;
            if det.abs() < 1e-12 {
                return false;
            }
            let xa = (mx * pb.y - pb.x * my) / det;
            let xb = (pa.x * my - mx * pa.y) / det;
            if !in_range(xa) || !in_range(xb) {
                return false;
            }
            v[a] = xa.clamp(0.0, max);
            v[b] = xb.clamp(0.0, max);
            true
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hexagon() -> Vec<Vec3> {
        (0..6)
            .map(|i| {
                let b = i as f64 * std::f64::consts::PI / 3.0;
                Vec3::new(0.5 * b.cos(), 0.5 * b.sin(), 0.0)
            })
            .collect()
    }

    fn working(failed: &[usize]) -> Vec<bool> {
        (0..6).map(|i| !failed.contains(&i)).collect()
    }

    /// Hand values for a hexagon with v_max = 1: all six at full; one failed, the opposite rotor
    /// must go to 0 (rotors at 60/300 deg balance 120/240 deg exactly): 4; an opposite pair: 4; an
    /// adjacent pair (120 and 180 deg): only 60 + 240 deg balance: 2; alternate three: 3;
    /// one rotor alone: 0 (it cannot be balanced).
    #[test]
    fn balanced_thrust_of_a_hexagon_at_hand_values() {
        let p = hexagon();
        for (failed, hand) in [
            (vec![], 6.0),
            (vec![0], 4.0),
            (vec![0, 3], 4.0),
            (vec![2, 3], 2.0),
            (vec![0, 2, 4], 3.0),
            (vec![1, 2, 3, 4, 5], 0.0),
        ] {
            let t = max_balanced_thrust(&p, 1.0, &working(&failed));
            assert!((t - hand).abs() < 1e-9, "{failed:?}: {t} vs {hand}");
        }
    }

    #[test]
    fn an_offset_centre_of_mass_lowers_it() {
        let com = Vec3::new(0.05, 0.0, 0.0);
        let p: Vec<Vec3> = hexagon().into_iter().map(|r| r - com).collect();
        let t = max_balanced_thrust(&p, 1.0, &working(&[]));
        assert!(t < 6.0 - 1e-3 && t > 5.0, "{t}");
    }

    #[test]
    fn nonsense_gives_zero() {
        let p = hexagon();
        assert_eq!(max_balanced_thrust(&p, f64::NAN, &working(&[])), 0.0);
        assert_eq!(max_balanced_thrust(&p, 1.0, &[]), 0.0);
    }
}
