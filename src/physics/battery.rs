//! A simple battery behind BATTERY_STATUS: the rotor energy of eq. 5.13 divided by an efficiency is
//! drawn from a pack of `cells` cells whose open-circuit voltage falls linearly with the charge.

use crate::config::link::BatteryConfig;

#[derive(Clone, Debug, PartialEq)]
pub struct Battery {
    config: BatteryConfig,
    /// Energy drawn from the pack, J.
    pub drawn_j: f64,
    /// Charge drawn, A s.
    pub charge_as: f64,
    /// Present current, A.
    pub current_a: f64,
    /// Present terminal voltage, V.
    pub voltage_v: f64,
}

impl Battery {
    pub fn new(config: &BatteryConfig) -> Battery {
        let mut b = Battery {
            config: config.clone(),
            drawn_j: 0.0,
            charge_as: 0.0,
            current_a: 0.0,
            voltage_v: 0.0,
        };
        b.voltage_v = b.open_circuit_v();
        b
    }

    /// New pack parameters (a PARAM_SET of BAT1_*); what was drawn stays drawn.
    pub fn reconfigure(&mut self, config: &BatteryConfig) {
        self.config = config.clone();
    }

    /// Capacity at the nominal (mean) voltage, J.
    pub fn capacity_j(&self) -> f64 {
        let nominal = 0.5
            * (self.config.cell_v_charged + self.config.cell_v_empty)
            * self.config.cells as f64;
        self.config.capacity_mah * 3.6 * nominal
    }

    /// State of charge in [0, 1].
    pub fn remaining(&self) -> f64 {
        (1.0 - self.drawn_j / self.capacity_j()).clamp(0.0, 1.0)
    }

    fn open_circuit_v(&self) -> f64 {
        let c = &self.config;
        c.cells as f64 * (c.cell_v_empty + (c.cell_v_charged - c.cell_v_empty) * self.remaining())
    }

    pub fn cell_voltage_v(&self) -> f64 {
        self.voltage_v / self.config.cells as f64
    }

    pub fn cells(&self) -> usize {
        self.config.cells as usize
    }

    /// Advances by the rotor energy `energy_j` (total since start, eq. 5.13) at `power_w`.
    pub fn update(&mut self, energy_j: f64, power_w: f64, dt: f64) {
        self.drawn_j = energy_j / self.config.efficiency;
        let p = (power_w / self.config.efficiency).max(0.0);
        let ocv = self.open_circuit_v();
        // P = V I with V = OCV - R I: the smaller root of R I^2 - OCV I + P = 0.
        let r = self.config.internal_resistance_ohm;
        let current = if r > 0.0 {
            let disc = (ocv * ocv - 4.0 * r * p).max(0.0);
            (ocv - disc.sqrt()) / (2.0 * r)
        } else {
            p / ocv.max(1e-3)
        };
        self.current_a = current;
        self.voltage_v = ocv - r * current;
        self.charge_as += current * dt.max(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> BatteryConfig {
        BatteryConfig {
            cells: 4,
            capacity_mah: 5000.0,
            cell_v_charged: 4.2,
            cell_v_empty: 3.5,
            internal_resistance_ohm: 0.0,
            efficiency: 1.0,
        }
    }

    #[test]
    fn full_pack_then_half_drawn() {
        let mut b = Battery::new(&cfg());
        assert!((b.voltage_v - 16.8).abs() < 1e-9);
        let half = b.capacity_j() / 2.0;
        b.update(half, 154.0, 1.0);
        assert!((b.remaining() - 0.5).abs() < 1e-9);
        assert!((b.voltage_v - 15.4).abs() < 1e-9);
        assert!((b.current_a - 10.0).abs() < 1e-9);
        assert!((b.charge_as - 10.0).abs() < 1e-9);
    }
}
