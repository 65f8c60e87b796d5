//! Configuration: vehicle, controller, world and simulation parameters.
//!
//! The defaults live in `config/*.toml` and are embedded in the binary, so the simulator runs with
//! no files. User files are overlaid on the defaults: a file need only contain the keys it changes.
//! Unknown keys, wrong types and invalid values are all reported at once, each naming the file,
//! the dotted key and the reason.

pub mod effects;
pub mod link;
pub mod model;
pub mod params;
pub mod plant;
pub(crate) mod reader;

use std::fmt;
use std::path::Path;

use reader::{Origins, Section, overlay};
use toml::{Table, Value};

pub use effects::{
    AeroTermsConfig, CeilingConfig, EffectsConfig, GroundEffectLaw, ImuConfig, TiltServoConfig,
    VoltageSagConfig,
};
pub use model::{ModelConfig, apply_model_file, apply_model_source};
pub use plant::{GustConfig, PlantConfig, UnmodelledConfig};
pub use reader::Origins as KeyOrigins;

/// The embedded `[model]` defaults (no extra terms).
pub const MODEL_DEFAULTS: &str = include_str!("../../config/model.toml");

/// The embedded default files, in load order.
pub const DEFAULT_FILES: [(&str, &str); 7] = [
    (
        "config/vehicle.toml",
        include_str!("../../config/vehicle.toml"),
    ),
    (
        "config/controller.toml",
        include_str!("../../config/controller.toml"),
    ),
    ("config/world.toml", include_str!("../../config/world.toml")),
    ("config/sim.toml", include_str!("../../config/sim.toml")),
    ("config/plant.toml", include_str!("../../config/plant.toml")),
    ("config/model.toml", MODEL_DEFAULTS),
    ("config/link.toml", include_str!("../../config/link.toml")),
];

/// One problem found in the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigIssue {
    /// The file that set (or should set) the key.
    pub file: String,
    /// Dotted key, e.g. `vehicle.limits.tilt_max_rad`.
    pub key: String,
    pub reason: String,
}

impl fmt::Display for ConfigIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.file, self.key, self.reason)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not valid TOML: {message}")]
    Syntax { file: String, message: String },
    #[error("{} problem(s) in the configuration:\n  {}", .0.len(), .0.iter().map(|i| i.to_string()).collect::<Vec<_>>().join("\n  "))]
    Invalid(Vec<ConfigIssue>),
}

/// The three control setups of chapter 5.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Setup {
    /// Free flight: no proximity effect in the plant or in the controller.
    Reference,
    /// Proximity effect in the plant only; the controller does not know it.
    ExtendedModel,
    /// Proximity effect in the plant, the allocation and the resting speed Omega_rest(d).
    ExtendedControl,
}

impl Setup {
    pub const ALL: [Setup; 3] = [
        Setup::Reference,
        Setup::ExtendedModel,
        Setup::ExtendedControl,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Setup::Reference => "reference",
            Setup::ExtendedModel => "extended-model",
            Setup::ExtendedControl => "extended-control",
        }
    }

    pub fn parse(s: &str) -> Option<Setup> {
        Setup::ALL.into_iter().find(|x| x.name() == s)
    }

    /// Whether the plant (truth) applies the proximity effect.
    pub fn plant_has_proximity(self) -> bool {
        match self {
            Setup::Reference => false,
            Setup::ExtendedModel | Setup::ExtendedControl => true,
        }
    }

    /// Whether the controller's allocation and cost know the proximity effect.
    pub fn controller_has_proximity(self) -> bool {
        match self {
            Setup::Reference | Setup::ExtendedModel => false,
            Setup::ExtendedControl => true,
        }
    }
}

impl fmt::Display for Setup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the controller's p_ddot and omega_dot in eq. 4.11 and 4.13 come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AccelerationFeedback {
    /// From the controller's model (eq. 4.3) and the measured Omega, alpha: the thesis controller.
    Model,
    /// From the accelerometer and the angular-acceleration estimate (incremental, INDI-like).
    Measured,
}

/// How eq. 4.9's pseudo-inverse weighs the actuator rates (docs/model.md item 9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Allocation {
    /// Minimum norm in (Omega_dot / Omega_rest, omega_alpha): our default.
    Normalised,
    /// The literal Moore-Penrose inverse of A in (Omega_dot, omega_alpha): the thesis' reading.
    /// Stiff: it needs a control and physics step of tens of microseconds.
    Plain,
}

impl Allocation {
    pub const NAMES: &str = "normalised or plain";

    pub fn parse(name: &str) -> Option<Allocation> {
        match name {
            "normalised" => Some(Allocation::Normalised),
            "plain" => Some(Allocation::Plain),
            _ => None,
        }
    }

    /// The unit of Omega_dot in the allocation, (rad/s)^2: Omega_rest, or 1 for the plain inverse.
    pub fn omega_scale(self, omega_rest: f64) -> f64 {
        match self {
            Allocation::Normalised => omega_rest,
            Allocation::Plain => 1.0,
        }
    }
}

/// Actuator limits of the plant (chosen for a 2 kg, 12-inch vehicle; the thesis gives none).
#[derive(Clone, Debug, PartialEq)]
pub struct LimitsConfig {
    /// Maximum rotor speed, rad/s.
    pub rotor_speed_max_rad_s: f64,
    /// Maximum |dOmega/dt| of the squared rotor speed, (rad/s)^2/s.
    pub rotor_accel_max_rad2_s3: f64,
    /// Tilt range about the arm axis, rad.
    pub tilt_min_rad: f64,
    pub tilt_max_rad: f64,
    /// Maximum tilt rate, rad/s.
    pub tilt_rate_max_rad_s: f64,
}

/// Parameters of the proximity law (eq. 3.4, 5.1-5.10).
#[derive(Clone, Debug, PartialEq)]
pub struct ProximityConfig {
    /// K_1 of eq. 3.4.
    pub k1: f64,
    /// K_2 of Table 5.1: the rotor radius in cm, rounded. It enters no equation; kept for reference.
    pub k2: f64,
    /// Distances below this are clamped (m), so lambda stays finite when a rotor touches a surface.
    pub min_distance_m: f64,
    /// Below this distance the thesis law holds unchanged (m).
    pub full_influence_height_m: f64,
    /// Above this distance the effect is zero (m); a C1 smoothstep joins the two.
    pub cutoff_height_m: f64,
}

/// The vehicle: Table 5.1 and Table 2.1.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleConfig {
    /// n, number of rotors.
    pub rotor_count: usize,
    /// m, kg.
    pub mass_kg: f64,
    /// Diagonal of the inertia J in body axes, kg m^2.
    pub inertia_kg_m2: [f64; 3],
    /// L, arm length, m.
    pub arm_length_m: f64,
    /// D, propeller diameter, inch.
    pub propeller_diameter_in: f64,
    /// c_f, N/(rad/s)^2.
    pub thrust_coefficient: f64,
    /// c_tau, N m/(rad/s)^2.
    pub torque_coefficient: f64,
    /// k_Pi in {-1, 1}.
    pub spin_directions: Vec<f64>,
    /// g, m/s^2.
    pub gravity_m_s2: f64,
    /// Height of the rotor plane above the feet, m.
    pub landing_gear_height_m: f64,
    pub limits: LimitsConfig,
    pub proximity: ProximityConfig,
    /// Arm angle of each rotor about body z, rad (key `arm_angles_deg`, optional; default
    /// (i-1) 2 pi / n, eq. 2.2). A quadrotor X has 45, 135, 225, 315 deg.
    pub arm_angles_rad: Vec<f64>,
    /// Centre of mass minus the geometric centre of the rotor layout, in B, m (optional key;
    /// default 0). Rotor positions relative to the CoM are O_Pi - this.
    pub com_offset_m: [f64; 3],
    /// Thrust of one rotor from its normalised command u in [0, 1] (optional; needed only to read
    /// logs with `u_i` columns).
    pub thrust_map: Option<ThrustMap>,
}

/// T(u) = c0 + c1 u + c2 u^2 per rotor, N, for normalised motor commands u in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustMap {
    /// [c0, c1, c2], N.
    pub coefficients_n: [f64; 3],
}

impl ThrustMap {
    /// Thrust for command u, N.
    pub fn thrust_n(&self, u: f64) -> f64 {
        let [c0, c1, c2] = self.coefficients_n;
        c0 + u * (c1 + u * c2)
    }
}

impl VehicleConfig {
    /// Rotor radius r in metres (D/2, D in inch).
    pub fn rotor_radius_m(&self) -> f64 {
        self.propeller_diameter_in * 0.0254 / 2.0
    }
}

/// The thesis controller (chapter 4), gains of Table 5.1.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    pub setup: Setup,
    pub acceleration_feedback: AccelerationFeedback,
    /// The weighting of eq. 4.9's pseudo-inverse.
    pub allocation: Allocation,
    /// K_p1..K_p3 diagonals (eq. 4.11): acceleration, velocity, position error gains.
    pub k_p1: [f64; 3],
    pub k_p2: [f64; 3],
    pub k_p3: [f64; 3],
    /// K_w1..K_w3 diagonals (eq. 4.13): angular acceleration, angular velocity, attitude gains.
    pub k_w1: [f64; 3],
    pub k_w2: [f64; 3],
    pub k_w3: [f64; 3],
    /// k_h1, k_h2 of eq. 4.15.
    pub k_h1: f64,
    pub k_h2: f64,
    /// w_min, rad/s; Omega_min = w_min^2.
    pub omega_min_rad_s: f64,
    /// k_H of eq. 4.19.
    pub k_h_step: f64,
    /// Damping added to A A^T before inversion (only matters when A nears rank loss).
    pub damping: f64,
}

/// An axis-aligned box in the world frame W.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceConfig {
    pub name: String,
    /// Centre of the box in W, m.
    pub center_m: [f64; 3],
    /// Edge lengths along x, y, z, m.
    pub size_m: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    /// Height of the ground plane in W, m.
    pub ground_z_m: f64,
    pub surfaces: Vec<SurfaceConfig>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    pub physics_rate_hz: u64,
    pub control_rate_hz: u64,
    pub log_rate_hz: u64,
    pub seed: u64,
}

impl SimConfig {
    /// Physics step in nanoseconds.
    pub fn dt_ns(&self) -> u64 {
        1_000_000_000 / self.physics_rate_hz.max(1)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    pub vehicle: VehicleConfig,
    pub controller: ControllerConfig,
    pub world: WorldConfig,
    pub sim: SimConfig,
    /// Truth-only effects of the plant (`[plant.unmodelled]`); never given to the controller.
    pub plant: PlantConfig,
    /// The controller's model beyond `vehicle` (`[model]`, or a `--model` file).
    pub model: ModelConfig,
    /// MAVLink links, identity, stream rates, battery and failsafes (`[link]`).
    pub link: link::LinkConfig,
}

impl Config {
    /// The vehicle the controller's model uses: the model file's, or the configured one.
    pub fn controller_vehicle(&self) -> &VehicleConfig {
        self.model.vehicle.as_ref().unwrap_or(&self.vehicle)
    }
}

/// Loads the embedded defaults overlaid with `files`, in order.
pub fn load(files: &[&Path]) -> Result<Config, ConfigError> {
    let sources = read_sources(files)?;
    from_sources(&as_refs(&sources))
}

/// Reads `files` into (file name, text) pairs for [`from_sources`].
pub fn read_sources(files: &[&Path]) -> Result<Vec<(String, String)>, ConfigError> {
    files.iter().map(|f| read_source(f)).collect()
}

/// Reads one file as (file name as shown in errors, text).
pub fn read_source(path: &Path) -> Result<(String, String), ConfigError> {
    let name = path.display().to_string();
    std::fs::read_to_string(path)
        .map(|text| (name.clone(), text))
        .map_err(|source| ConfigError::Io { file: name, source })
}

/// Borrows owned (name, text) pairs in the form [`from_sources`] takes.
pub fn as_refs(sources: &[(String, String)]) -> Vec<(&str, &str)> {
    sources
        .iter()
        .map(|(n, t)| (n.as_str(), t.as_str()))
        .collect()
}

/// The world of `files` (config files overlaid on the defaults, as `--config` takes them) if
/// one of them has a `[world]` section, with the file names that gave it.
pub fn world_of_files(files: &[&Path]) -> Result<Option<(WorldConfig, String)>, ConfigError> {
    let sources = read_sources(files)?;
    let mut named = Vec::new();
    for (name, text) in &sources {
        if parse_toml(name, text)?.contains_key("world") {
            named.push(name.clone());
        }
    }
    if named.is_empty() {
        return Ok(None);
    }
    Ok(Some((
        from_sources(&as_refs(&sources))?.world,
        named.join(", "),
    )))
}

/// A world file: its `[world]` section alone (ground plane at `ground_z_m`, default 0, and its
/// surfaces; none of the embedded default world's surfaces).
pub fn read_world_file(path: &Path) -> Result<WorldConfig, ConfigError> {
    let (name, text) = read_source(path)?;
    let mut table = parse_toml(&name, &text)?;
    let Some(Value::Table(mut world)) = table.remove("world") else {
        return Err(ConfigError::Invalid(vec![ConfigIssue {
            file: name,
            key: "world".into(),
            reason:
                "no [world] section (the simulator's schema: ground_z_m and [[world.surface]] boxes)"
                    .into(),
        }]));
    };
    world.entry("ground_z_m").or_insert(Value::Float(0.0));
    let mut doc = Table::new();
    doc.insert("world".into(), Value::Table(world));
    let origins = Origins::new(&name);
    let mut issues = Vec::new();
    let c = read_world(&doc, &origins, &mut issues);
    for key in table.keys() {
        issues.push(ConfigIssue {
            file: name.clone(),
            key: key.clone(),
            reason: "a world file holds only [world]".into(),
        });
    }
    if issues.is_empty() {
        Ok(c)
    } else {
        Err(ConfigError::Invalid(issues))
    }
}

/// The embedded default configuration.
pub fn default_config() -> Result<Config, ConfigError> {
    from_sources(&[])
}

/// Parses TOML text; a syntax error names `file`.
pub fn parse_toml(file: &str, text: &str) -> Result<Table, ConfigError> {
    text.parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax {
            file: file.to_string(),
            message: e.to_string(),
        })
}

/// Parses `(file name, text)` pairs overlaid on the embedded defaults.
pub fn from_sources(sources: &[(&str, &str)]) -> Result<Config, ConfigError> {
    let mut doc = Table::new();
    let mut origins = Origins::new("config (embedded defaults)");
    for (name, text) in DEFAULT_FILES.iter().chain(sources.iter()) {
        let table: Table = parse_toml(name, text)?;
        overlay(&mut doc, table, name, "", &mut origins);
    }
    read_document(&doc, &origins)
}

/// Reads and validates a merged document.
pub fn read_document(doc: &Table, origins: &Origins) -> Result<Config, ConfigError> {
    let mut issues = Vec::new();
    let vehicle = read_vehicle(doc, origins, &mut issues);
    let controller = read_controller(doc, origins, &mut issues);
    let world = read_world(doc, origins, &mut issues);
    let sim = read_sim(doc, origins, &mut issues);
    let plant = plant::read_plant(doc, origins, &mut issues, vehicle.rotor_count);
    let model = model::read_model(doc, origins, &mut issues, vehicle.rotor_count);
    let link = link::read_link(doc, origins, &mut issues);
    for key in doc.keys() {
        if ![
            "vehicle",
            "controller",
            "world",
            "sim",
            "plant",
            "model",
            "link",
        ]
        .contains(&key.as_str())
        {
            issues.push(ConfigIssue {
                file: origins.file_of(key).to_string(),
                key: key.clone(),
                reason: "unknown section".into(),
            });
        }
    }
    if issues.is_empty() {
        Ok(Config {
            vehicle,
            controller,
            world,
            sim,
            plant,
            model,
            link,
        })
    } else {
        Err(ConfigError::Invalid(issues))
    }
}

pub(crate) fn read_vehicle(
    doc: &Table,
    origins: &Origins,
    issues: &mut Vec<ConfigIssue>,
) -> VehicleConfig {
    let mut s = Section::root(doc, "vehicle", origins, issues);
    let rotor_count = s.u64("rotor_count") as usize;
    if rotor_count < 3 && s.has("rotor_count") {
        s.problem(
            "rotor_count",
            format!("must be at least 3, got {rotor_count}"),
        );
    }
    let mass_kg = s.positive("mass_kg");
    let inertia_kg_m2 = s.vec3("inertia_kg_m2");
    if inertia_kg_m2.iter().any(|j| *j <= 0.0) {
        s.problem("inertia_kg_m2", "every diagonal entry must be > 0");
    }
    let arm_length_m = s.positive("arm_length_m");
    let propeller_diameter_in = s.positive("propeller_diameter_in");
    let thrust_coefficient = s.positive("thrust_coefficient");
    let torque_coefficient = s.positive("torque_coefficient");
    let spin_directions = s.f64_array("spin_directions");
    if spin_directions.len() != rotor_count {
        s.problem(
            "spin_directions",
            format!(
                "needs one entry per rotor ({rotor_count}), found {}",
                spin_directions.len()
            ),
        );
    }
    if spin_directions.iter().any(|k| *k != 1.0 && *k != -1.0) {
        s.problem("spin_directions", "every entry must be 1 or -1");
    } else if spin_directions.iter().sum::<f64>() != 0.0 {
        s.problem(
            "spin_directions",
            "must sum to zero, or yaw cannot be balanced at hover",
        );
    }
    let gravity_m_s2 = s.positive("gravity_m_s2");
    let landing_gear_height_m = s.non_negative("landing_gear_height_m");
    let limits = {
        let mut l = s.section("limits");
        let limits = LimitsConfig {
            rotor_speed_max_rad_s: l.positive("rotor_speed_max_rad_s"),
            rotor_accel_max_rad2_s3: l.positive("rotor_accel_max_rad2_s3"),
            tilt_min_rad: l.f64("tilt_min_rad"),
            tilt_max_rad: l.f64("tilt_max_rad"),
            tilt_rate_max_rad_s: l.positive("tilt_rate_max_rad_s"),
        };
        if limits.tilt_min_rad >= limits.tilt_max_rad {
            l.problem("tilt_min_rad", "must be less than tilt_max_rad");
        }
        if limits.tilt_min_rad > 0.0 || limits.tilt_max_rad < 0.0 {
            l.problem(
                "tilt_min_rad",
                "the tilt range must contain 0 (rotors upright)",
            );
        }
        l.finish();
        limits
    };
    let proximity = {
        let mut p = s.section("proximity");
        let proximity = ProximityConfig {
            k1: p.positive("k1"),
            k2: p.positive("k2"),
            min_distance_m: p.positive("min_distance_m"),
            full_influence_height_m: p.positive("full_influence_height_m"),
            cutoff_height_m: p.positive("cutoff_height_m"),
        };
        if proximity.full_influence_height_m >= proximity.cutoff_height_m {
            p.problem(
                "cutoff_height_m",
                "must be greater than full_influence_height_m",
            );
        }
        p.finish();
        proximity
    };
    let arm_angles_rad = read_arm_angles(&mut s, rotor_count);
    let com_offset_m = if s.has("com_offset_m") {
        s.vec3("com_offset_m")
    } else {
        [0.0; 3]
    };
    let thrust_map = s.has("thrust_map").then(|| {
        let mut t = s.section("thrust_map");
        let c = t.f64_array("coefficients_n");
        if c.len() != 3 {
            t.problem(
                "coefficients_n",
                format!(
                    "expected [c0, c1, c2] of T(u) = c0 + c1 u + c2 u^2 in N, found {} numbers",
                    c.len()
                ),
            );
        }
        t.finish();
        ThrustMap {
            coefficients_n: [0, 1, 2].map(|k| c.get(k).copied().unwrap_or(f64::NAN)),
        }
    });
    let v = VehicleConfig {
        rotor_count,
        mass_kg,
        inertia_kg_m2,
        arm_length_m,
        propeller_diameter_in,
        thrust_coefficient,
        torque_coefficient,
        spin_directions,
        gravity_m_s2,
        landing_gear_height_m,
        limits,
        proximity,
        arm_angles_rad,
        com_offset_m,
        thrust_map,
    };
    let hover_omega =
        (v.mass_kg * v.gravity_m_s2 / (v.rotor_count as f64 * v.thrust_coefficient)).sqrt();
    if hover_omega.is_finite() && v.limits.rotor_speed_max_rad_s <= hover_omega * 1.1 {
        s.problem(
            "limits.rotor_speed_max_rad_s",
            format!("must exceed 1.1 x the hover speed {hover_omega:.1} rad/s to leave margin for control"),
        );
    }
    s.finish();
    v
}

/// `arm_angles_deg` when given (one per rotor), else eq. 2.2: (i-1) 2 pi / n.
fn read_arm_angles(s: &mut Section, rotor_count: usize) -> Vec<f64> {
    let default = (0..rotor_count)
        .map(|i| i as f64 * 2.0 * std::f64::consts::PI / rotor_count as f64)
        .collect();
    if !s.has("arm_angles_deg") {
        return default;
    }
    let deg = s.f64_array("arm_angles_deg");
    if deg.len() != rotor_count {
        s.problem(
            "arm_angles_deg",
            format!(
                "needs one angle per rotor ({rotor_count}), found {}",
                deg.len()
            ),
        );
        return default;
    }
    deg.iter().map(|d| d.to_radians()).collect()
}

/// The vehicle as a `[vehicle]` table that [`read_vehicle`] reads back to the same values
/// (arm angles and CoM offset written explicitly).
pub fn vehicle_to_toml(v: &VehicleConfig) -> Table {
    use toml::Value;
    let num = Value::Float;
    let arr = |xs: &[f64]| Value::Array(xs.iter().map(|x| Value::Float(*x)).collect());
    let table = |pairs: Vec<(&str, Value)>| {
        Value::Table(pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
    };
    let l = &v.limits;
    let p = &v.proximity;
    let arm_deg: Vec<f64> = v.arm_angles_rad.iter().map(|a| a.to_degrees()).collect();
    let mut pairs = vec![
        ("rotor_count", Value::Integer(v.rotor_count as i64)),
        ("mass_kg", num(v.mass_kg)),
        ("inertia_kg_m2", arr(&v.inertia_kg_m2)),
        ("arm_length_m", num(v.arm_length_m)),
        ("arm_angles_deg", arr(&arm_deg)),
        ("com_offset_m", arr(&v.com_offset_m)),
        ("propeller_diameter_in", num(v.propeller_diameter_in)),
        ("thrust_coefficient", num(v.thrust_coefficient)),
        ("torque_coefficient", num(v.torque_coefficient)),
        ("spin_directions", arr(&v.spin_directions)),
        ("gravity_m_s2", num(v.gravity_m_s2)),
        ("landing_gear_height_m", num(v.landing_gear_height_m)),
        (
            "limits",
            table(vec![
                ("rotor_speed_max_rad_s", num(l.rotor_speed_max_rad_s)),
                ("rotor_accel_max_rad2_s3", num(l.rotor_accel_max_rad2_s3)),
                ("tilt_min_rad", num(l.tilt_min_rad)),
                ("tilt_max_rad", num(l.tilt_max_rad)),
                ("tilt_rate_max_rad_s", num(l.tilt_rate_max_rad_s)),
            ]),
        ),
        (
            "proximity",
            table(vec![
                ("k1", num(p.k1)),
                ("k2", num(p.k2)),
                ("min_distance_m", num(p.min_distance_m)),
                ("full_influence_height_m", num(p.full_influence_height_m)),
                ("cutoff_height_m", num(p.cutoff_height_m)),
            ]),
        ),
    ];
    if let Some(t) = &v.thrust_map {
        pairs.push((
            "thrust_map",
            table(vec![("coefficients_n", arr(&t.coefficients_n))]),
        ));
    }
    pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

fn read_controller(
    doc: &Table,
    origins: &Origins,
    issues: &mut Vec<ConfigIssue>,
) -> ControllerConfig {
    let mut s = Section::root(doc, "controller", origins, issues);
    let setup_name = s.string("setup");
    let setup = match Setup::parse(&setup_name) {
        Some(x) => x,
        None => {
            if s.has("setup") {
                s.problem(
                    "setup",
                    format!("unknown setup \"{setup_name}\"; expected reference, extended-model or extended-control"),
                );
            }
            Setup::ExtendedControl
        }
    };
    let feedback_name = s.string("acceleration_feedback");
    let acceleration_feedback = match feedback_name.as_str() {
        "model" => AccelerationFeedback::Model,
        "measured" => AccelerationFeedback::Measured,
        other => {
            if s.has("acceleration_feedback") {
                s.problem(
                    "acceleration_feedback",
                    format!("unknown value \"{other}\"; expected model or measured"),
                );
            }
            AccelerationFeedback::Model
        }
    };
    let allocation_name = s.string("allocation");
    let allocation = Allocation::parse(&allocation_name).unwrap_or_else(|| {
        if s.has("allocation") {
            s.problem(
                "allocation",
                format!(
                    "unknown value \"{allocation_name}\"; expected {}",
                    Allocation::NAMES
                ),
            );
        }
        Allocation::Normalised
    });
    let gains = |s: &mut Section, key: &str| {
        let g = s.vec3(key);
        if g.iter().any(|x| *x <= 0.0) {
            s.problem(key, "gains must be positive (positive definite diagonal)");
        }
        g
    };
    let k_p1 = gains(&mut s, "k_p1");
    let k_p2 = gains(&mut s, "k_p2");
    let k_p3 = gains(&mut s, "k_p3");
    let k_w1 = gains(&mut s, "k_w1");
    let k_w2 = gains(&mut s, "k_w2");
    let k_w3 = gains(&mut s, "k_w3");
    for (name, k1, k2, k3) in [("k_p", k_p1, k_p2, k_p3), ("k_w", k_w1, k_w2, k_w3)] {
        for axis in unstable_axes(k1, k2, k3) {
            s.problem(
                &format!("{name}3"),
                format!("axis {axis}: {name}1*{name}2 must exceed {name}3 for a Hurwitz error polynomial"),
            );
        }
    }
    let c = ControllerConfig {
        setup,
        acceleration_feedback,
        allocation,
        k_p1,
        k_p2,
        k_p3,
        k_w1,
        k_w2,
        k_w3,
        k_h1: s.positive("k_h1"),
        k_h2: s.positive("k_h2"),
        omega_min_rad_s: s.positive("omega_min_rad_s"),
        k_h_step: s.positive("k_h_step"),
        damping: s.non_negative("damping"),
    };
    s.finish();
    c
}

pub(crate) fn read_world(
    doc: &Table,
    origins: &Origins,
    issues: &mut Vec<ConfigIssue>,
) -> WorldConfig {
    let mut s = Section::root(doc, "world", origins, issues);
    let ground_z_m = s.f64("ground_z_m");
    let mut surfaces = Vec::new();
    for (path, table) in s.table_array("surface") {
        let mut e = s.element(path, table);
        let surface = SurfaceConfig {
            name: e.string("name"),
            center_m: e.vec3("center_m"),
            size_m: e.vec3("size_m"),
        };
        if surface.size_m.iter().any(|x| *x <= 0.0) {
            e.problem("size_m", "every edge must be > 0");
        }
        e.finish();
        surfaces.push(surface);
    }
    s.finish();
    WorldConfig {
        ground_z_m,
        surfaces,
    }
}

fn read_sim(doc: &Table, origins: &Origins, issues: &mut Vec<ConfigIssue>) -> SimConfig {
    let mut s = Section::root(doc, "sim", origins, issues);
    let c = SimConfig {
        physics_rate_hz: s.u64("physics_rate_hz"),
        control_rate_hz: s.u64("control_rate_hz"),
        log_rate_hz: s.u64("log_rate_hz"),
        seed: s.u64("seed"),
    };
    if c.physics_rate_hz == 0 || 1_000_000_000 % c.physics_rate_hz != 0 {
        s.problem(
            "physics_rate_hz",
            "must be > 0 and divide 1e9 so that the step is a whole number of ns",
        );
    }
    for (key, rate) in [
        ("control_rate_hz", c.control_rate_hz),
        ("log_rate_hz", c.log_rate_hz),
    ] {
        if rate == 0 || !c.physics_rate_hz.is_multiple_of(rate) {
            s.problem(
                key,
                format!(
                    "must be > 0 and divide physics_rate_hz ({})",
                    c.physics_rate_hz
                ),
            );
        }
    }
    s.finish();
    c
}

/// The axes whose error polynomial s^3 + k1 s^2 + k2 s + k3 (eq. 4.11, 4.13) is not Hurwitz.
/// With all k > 0 (checked apart), it is Hurwitz iff k1 k2 > k3 (Routh). The one such check.
pub fn unstable_axes(k1: [f64; 3], k2: [f64; 3], k3: [f64; 3]) -> impl Iterator<Item = usize> {
    (0..3).filter(move |&axis| k1[axis] * k2[axis] <= k3[axis])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_defaults_load_and_match_table_5_1() {
        let c = default_config().expect("defaults are valid");
        assert_eq!(c.vehicle.rotor_count, 6);
        assert_eq!(c.vehicle.mass_kg, 2.0);
        assert_eq!(c.vehicle.thrust_coefficient, 1e-3);
        assert_eq!(c.controller.k_p3, [100.0; 3]);
        assert!((c.vehicle.rotor_radius_m() - 0.1524).abs() < 1e-12);
    }

    #[test]
    fn an_unknown_allocation_names_the_key_and_the_allowed_values() {
        let err = from_sources(&[("my.toml", "[controller]\nallocation = \"raw\"\n")]).unwrap_err();
        let ConfigError::Invalid(issues) = err else {
            panic!("expected Invalid, got {err}")
        };
        assert!(
            issues.iter().any(|i| i.key == "controller.allocation"
                && i.reason.contains("\"raw\"")
                && i.reason.contains("normalised or plain")),
            "{issues:?}"
        );
        let plain = from_sources(&[("p.toml", "[controller]\nallocation = \"plain\"\n")]).unwrap();
        assert_eq!(plain.controller.allocation, Allocation::Plain);
        assert_eq!(
            default_config().unwrap().controller.allocation,
            Allocation::Normalised
        );
    }

    #[test]
    fn every_problem_is_reported_at_once_with_file_and_key() {
        let bad = "[vehicle]\nmass_kg = -2.0\nwingspan = 3\n[vehicle.limits]\ntilt_min_rad = 1.2\n\
                   [controller]\nsetup = \"fast\"\n[sim]\ncontrol_rate_hz = 300\n";
        let err = from_sources(&[("my.toml", bad)]).unwrap_err();
        let ConfigError::Invalid(issues) = err else {
            panic!("expected Invalid, got {err}")
        };
        let has = |key: &str, needle: &str| {
            issues
                .iter()
                .any(|i| i.file == "my.toml" && i.key == key && i.reason.contains(needle))
        };
        assert!(has("vehicle.mass_kg", "> 0"), "{issues:?}");
        assert!(has("vehicle.wingspan", "unknown key"), "{issues:?}");
        assert!(
            has("vehicle.limits.tilt_min_rad", "less than"),
            "{issues:?}"
        );
        assert!(has("controller.setup", "unknown setup"), "{issues:?}");
        assert!(has("sim.control_rate_hz", "divide"), "{issues:?}");
        assert_eq!(issues.len(), 6, "{issues:#?}"); // + tilt range must contain 0
    }

    #[test]
    fn wrong_type_and_syntax_errors_name_the_file() {
        let err = from_sources(&[("a.toml", "[vehicle]\nmass_kg = \"two\"\n")]).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("a.toml: vehicle.mass_kg: expected a number"),
            "{msg}"
        );
        let err = from_sources(&[("b.toml", "[vehicle\nmass_kg = 2")]).unwrap_err();
        assert!(
            matches!(err, ConfigError::Syntax { ref file, .. } if file == "b.toml"),
            "{err}"
        );
    }

    #[test]
    fn a_user_file_overrides_only_what_it_names() {
        let c = from_sources(&[("u.toml", "[vehicle]\nmass_kg = 2.5\n")]).unwrap();
        assert_eq!(c.vehicle.mass_kg, 2.5);
        assert_eq!(c.vehicle.arm_length_m, 0.5);
    }

    #[test]
    fn spin_directions_must_balance() {
        let err = from_sources(&[(
            "s.toml",
            "[vehicle]\nspin_directions = [1, 1, 1, -1, 1, -1]\n",
        )])
        .unwrap_err();
        assert!(err.to_string().contains("sum to zero"), "{err}");
    }
}
