//! `tiltsim identify`: from flight logs to the missing effect.
//!
//! 1. [`signals`]: read each log's signals for the vehicle (rotor speeds, thrusts or commands;
//!    tilts; accelerometer or velocity), marking unusable rows.
//! 2. [`residual`]: the residual body wrench between the measurements and the nominal model
//!    (eq. 2.3-2.7 with lambda), smoothed consistently by [`smoother`].
//! 3. [`candidates`]: a library of terms tagged with the effect they stand for, plus generic ones.
//! 4. [`select`]: forward selection by contiguous-block cross-validation, with plausibility,
//!    significance and ambiguity checks; parameters with jackknife standard errors.
//! 5. [`report`]: `report.json`, `report.md`, `identified.toml`; [`plots`]: PNG figures.
//!
//! The library works from logs only (no simulator); see `docs/identify.md`.

pub mod candidates;
pub mod finish;
pub mod fit;
pub mod generic;
pub mod plots;
pub mod report;
pub mod residual;
pub mod scorer;
pub mod select;
pub mod signals;
pub mod smoother;
pub mod term;

use std::time::Instant;

use crate::config::{VehicleConfig, WorldConfig};
use crate::log::FlightLog;
use crate::model::Geometry;
use crate::world::World;
use candidates::Library;
use residual::{FitData, Layout};
use select::Selection;
use signals::Signals;

#[derive(Debug, thiserror::Error)]
pub enum IdentError {
    #[error("{file}:{line}: missing column \"{column}\" ({why})")]
    MissingColumn {
        file: String,
        line: usize,
        column: String,
        why: String,
    },
    #[error(
        "{file}:{line}: column \"{column}\" belongs to a rotor the vehicle does not have (the vehicle file has {vehicle_rotors} rotors)"
    )]
    RotorCount {
        file: String,
        line: usize,
        column: String,
        vehicle_rotors: usize,
    },
    #[error(
        "{file}: the log gives motor commands u_i but the vehicle file has no [vehicle.thrust_map]"
    )]
    NoThrustMap { file: String },
    #[error(
        "not enough usable data: {points} fit points over {seconds:.1} s (need a run of at least {need} consecutive usable rows, and {min_points} points in all)"
    )]
    TooShort {
        points: usize,
        seconds: f64,
        need: usize,
        min_points: usize,
    },
}

/// The world of the declared model: where its proximity effect (eq. 5.1-5.10) comes from when a
/// log has no `lambda_i` / `d_surface_i` columns.
#[derive(Clone, Debug, PartialEq)]
pub struct DeclaredWorld {
    pub world: World,
    /// Where it was read from, for the report.
    pub source: String,
}

impl DeclaredWorld {
    pub fn new(world: &WorldConfig, source: impl Into<String>) -> DeclaredWorld {
        DeclaredWorld {
            world: World::from_config(world),
            source: source.into(),
        }
    }
}

/// Settings of the identification.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOptions {
    /// Half width of the smoothing window, s.
    pub half_window_s: f64,
    /// Number of contiguous cross-validation blocks over all logs.
    pub blocks: usize,
    /// The world the logs were flown in (None: lambda = 1 unless a log has `lambda_i`).
    pub world: Option<DeclaredWorld>,
}

impl Default for IdentifyOptions {
    fn default() -> IdentifyOptions {
        IdentifyOptions {
            half_window_s: 0.1,
            blocks: 10,
            world: None,
        }
    }
}

/// Fewest fit points worth a fit.
const MIN_POINTS: usize = 40;

/// Everything an identification found, for the report.
pub struct Identification<'a> {
    pub signals: &'a [Signals],
    pub data: &'a FitData<'a>,
    pub library: &'a Library<'a>,
    pub selection: Selection,
    pub vehicle: VehicleConfig,
    /// Wall-clock time of the fit, s.
    pub elapsed_s: f64,
}

/// Reads the signals of every log (errors name file, line and column); the declared model's
/// lambda comes from the log's columns, else from `world`, else it is 1.
pub fn read_signals(
    logs: &[FlightLog],
    vehicle: &VehicleConfig,
    world: Option<&DeclaredWorld>,
) -> Result<Vec<Signals>, IdentError> {
    let geom = Geometry::from_config(vehicle);
    logs.iter()
        .map(|l| Signals::from_log(l, vehicle, &geom, world))
        .collect()
}

/// Checks that the data can be fitted.
pub fn check_size(data: &FitData) -> Result<(), IdentError> {
    if data.len() < MIN_POINTS || data.blocks.len() < 2 {
        return Err(IdentError::TooShort {
            points: data.len(),
            seconds: data.duration_s(),
            need: 2 * data.half_window + 1,
            min_points: MIN_POINTS,
        });
    }
    Ok(())
}

/// The fit layout for the options.
pub fn layout(opts: &IdentifyOptions) -> Layout {
    Layout {
        half_window_s: opts.half_window_s,
        blocks: opts.blocks,
    }
}

/// Runs the selection on prepared data.
pub fn identify<'a>(
    signals: &'a [Signals],
    data: &'a FitData<'a>,
    library: &'a Library<'a>,
    vehicle: &VehicleConfig,
) -> Identification<'a> {
    let start = Instant::now();
    let selection = select::select(library);
    Identification {
        signals,
        data,
        library,
        selection,
        vehicle: vehicle.clone(),
        elapsed_s: start.elapsed().as_secs_f64(),
    }
}

/// What [`run`] wrote.
pub struct RunOutput {
    pub report: report::Report,
    pub files: Vec<std::path::PathBuf>,
}

/// Identifies from `logs` for `vehicle` and writes the report, the figures and
/// `identified.toml` into `out`.
pub fn run(
    logs: &[FlightLog],
    vehicle: &VehicleConfig,
    opts: &IdentifyOptions,
    out: &std::path::Path,
) -> Result<RunOutput, Box<dyn std::error::Error + Send + Sync>> {
    let start = Instant::now();
    let signals = read_signals(logs, vehicle, opts.world.as_ref())?;
    let geom = Geometry::from_config(vehicle);
    tracing::debug!(seconds = start.elapsed().as_secs_f64(), "signals read");
    let data = FitData::build(&signals, &geom, layout(opts));
    check_size(&data)?;
    tracing::debug!(
        seconds = start.elapsed().as_secs_f64(),
        points = data.len(),
        "residual built"
    );
    let library = Library::new(&data);
    tracing::debug!(seconds = start.elapsed().as_secs_f64(), "library built");
    let mut id = identify(&signals, &data, &library, vehicle);
    tracing::debug!(seconds = start.elapsed().as_secs_f64(), "selection done");
    id.elapsed_s = start.elapsed().as_secs_f64();
    let report = report::build(&id);
    report::write_files(&id, &report, out)?;
    let mut files = vec![
        out.join("report.json"),
        out.join("report.md"),
        out.join("identified.toml"),
    ];
    files.extend(plots::draw_all(&id, out)?);
    tracing::info!(conclusion = %report.conclusion, seconds = id.elapsed_s, "identification done");
    Ok(RunOutput { report, files })
}
