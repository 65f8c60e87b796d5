//! Generators and fixtures shared by the integration tests.

#![allow(dead_code)]

use proptest::prelude::*;
use tiltsim::config::{Config, default_config};
use tiltsim::model::allocation::RotorInputs;
use tiltsim::model::{Geometry, Mat3};

pub fn thesis_config() -> Config {
    default_config().expect("embedded defaults are valid")
}

pub fn thesis_geometry() -> Geometry {
    Geometry::from_config(&thesis_config().vehicle)
}

/// Rotor states inside the actuator limits, with rotors spinning (Omega well above 0).
pub fn rotor_inputs() -> impl Strategy<Value = RotorInputs> {
    (
        prop::array::uniform6(-1.0f64..1.0),
        prop::array::uniform6(500.0f64..8000.0),
        prop::array::uniform6(1.0f64..1.3),
        prop::array::uniform6(-0.5f64..0.5),
    )
        .prop_map(|(alpha, omega_sq, lambda, dlambda_dalpha)| RotorInputs {
            alpha,
            omega_sq,
            lambda,
            dlambda_dalpha,
        })
}

/// Attitudes within +-60 deg of level, any heading.
pub fn attitude() -> impl Strategy<Value = Mat3> {
    (-1.0f64..1.0, -1.0f64..1.0, -3.1f64..3.1)
        .prop_map(|(r, p, y)| *nalgebra::Rotation3::from_euler_angles(r, p, y).matrix())
}
pub mod ident;
pub mod quad;
