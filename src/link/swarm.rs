//! The vehicles of a swarm: PX4 SITL instance i on a grid, and the check that their system ids
//! and ports do not collide.

use super::sitl::{SWARM_SPACING_M, SitlError};
use crate::config::Config;

/// Vehicle i of `count`: instance i's identity and ports, its place on the grid.
pub(super) fn swarm_member(base: &Config, i: usize, count: usize) -> Config {
    let mut c = base.clone();
    if count == 1 {
        return c;
    }
    c.link = base.link.for_instance(i as u16);
    let columns = (count as f64).sqrt().ceil() as usize;
    c.link.start_xy_m[0] += (i % columns) as f64 * SWARM_SPACING_M;
    c.link.start_xy_m[1] += (i / columns) as f64 * SWARM_SPACING_M;
    c
}

/// Every vehicle needs its own system id, and a vehicle whose link sends to another vehicle's
/// socket would take that vehicle's traffic (PX4's API ports 14540 + i reach the local ports
/// 14580 + j from instance 40 on).
pub(super) fn check_ports(configs: &[Config]) -> Result<(), SitlError> {
    let local: Vec<(usize, &str, u16)> = configs
        .iter()
        .enumerate()
        .flat_map(|(i, c)| {
            c.link
                .endpoints
                .iter()
                .map(move |e| (i, e.name.as_str(), e.local_port))
        })
        .filter(|(_, _, p)| *p != 0)
        .collect();
    for (i, c) in configs.iter().enumerate() {
        if let Some(j) = configs[..i]
            .iter()
            .position(|o| o.link.system_id == c.link.system_id)
        {
            return Err(SitlError::Swarm(format!(
                "vehicle {i} would have system id {} like vehicle {j}; with system_id = {} \
                 at most {} vehicles fit in 1..=254",
                c.link.system_id,
                configs[0].link.system_id,
                255 - configs[0].link.system_id as usize
            )));
        }
        for e in &c.link.endpoints {
            if !e.remote.ip().is_loopback() {
                continue;
            }
            if let Some((j, name, _)) = local.iter().find(|(_, _, p)| *p == e.remote.port()) {
                return Err(SitlError::Swarm(format!(
                    "vehicle {i}'s {} link would send to {}, the {name} port of vehicle {j}; \
                     use fewer vehicles or move the port bases in [link.*] (local_port = 0 picks free ports)",
                    e.name, e.remote
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_swarm_member_is_its_instance_on_the_grid() {
        let base = crate::config::default_config().unwrap();
        let c = swarm_member(&base, 5, 9);
        assert_eq!(c.link.system_id, 6);
        assert_eq!(c.link.endpoints[1].local_port, 14585);
        assert_eq!(c.link.endpoints[1].remote.port(), 14545);
        // 3 columns: vehicle 5 is column 2 of row 1.
        assert_eq!(c.link.start_xy_m, [4.0, 2.0]);
        assert_eq!(swarm_member(&base, 0, 1), base);
    }
}
