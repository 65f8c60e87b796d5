//! Runs a set of flights x setups and writes, per run, a flight log and a figure, and for the set
//! `summary.md` and `summary.json` plus one energy figure per flight.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::fault::ScheduledFault;
use super::scenario::{Mission, RunSummary, Sample, fill_energy_ratios, fly_with_faults};
use crate::config::{Config, Setup};
use crate::log::mcap;
use crate::log::reader::FlightLog;
use crate::model::Geometry;
use crate::plot;

type BoxError = Box<dyn std::error::Error + Send + Sync>;

#[derive(Serialize)]
struct SummaryFile<'a> {
    tool: String,
    runs: &'a [RunSummary],
}

/// Flies every mission in every setup; writes everything under `out`. `progress` gets one line
/// per run. Returns the summaries.
pub fn run_and_write(
    config: &Config,
    missions: &[Mission],
    setups: &[Setup],
    faults: &[ScheduledFault],
    out: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<RunSummary>, BoxError> {
    let mut runs = Vec::new();
    let total = missions.len() * setups.len();
    let mut k = 0;
    for mission in missions {
        let mut samples: Vec<(Setup, Vec<Sample>)> = Vec::new();
        for &setup in setups {
            k += 1;
            let dir = out.join(&mission.name).join(setup.name());
            fs::create_dir_all(&dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            let log_path = dir.join("flight.csv");
            let file = fs::File::create(&log_path)
                .map_err(|e| format!("cannot create {}: {e}", log_path.display()))?;
            let mut w = BufWriter::new(file);
            let wall = std::time::Instant::now();
            let result = fly_with_faults(config, mission, setup, faults, Some(&mut w))?;
            let wall = wall.elapsed().as_secs_f64();
            w.flush()
                .map_err(|e| format!("cannot write {}: {e}", log_path.display()))?;
            drop(w);
            // the recording is made from the log just written, so the two agree row for row
            let log = FlightLog::read(&log_path)?;
            let geom = Geometry::from_config(&config.vehicle);
            mcap::write_flight_log(&log, &geom, &dir.join("flight.mcap"))?;
            let fig = dir.join("flight.png");
            plot::flight_figure(
                &fig,
                &format!("{}: {}", mission.name, setup),
                &result.samples,
            )?;
            let s = &result.summary;
            progress(&format!(
                "[{k}/{total}] {}/{}: {:.1} s simulated in {:.2} s ({:.0}x real time), energy {:.3} J, \
                 RMS error {:.4} m, goal {}{}",
                mission.name,
                setup,
                s.duration_s,
                wall,
                s.duration_s / wall.max(1e-9),
                s.energy_j,
                s.rms_position_error_m,
                if s.reached_goal {
                    "reached"
                } else {
                    "NOT reached"
                },
                s.stopped
                    .as_ref()
                    .map_or(String::new(), |why| format!("; stopped: {why}"))
            ));
            runs.push(result.summary);
            samples.push((setup, result.samples));
        }
        let refs: Vec<(Setup, &[Sample])> =
            samples.iter().map(|(s, v)| (*s, v.as_slice())).collect();
        plot::energy_figure(
            &out.join(&mission.name).join("energy.png"),
            &format!("{}: energy", mission.name),
            &refs,
        )?;
    }
    fill_energy_ratios(&mut runs);
    let json = serde_json::to_string_pretty(&SummaryFile {
        tool: format!("tiltsim {}", env!("CARGO_PKG_VERSION")),
        runs: &runs,
    })?;
    write(&out.join("summary.json"), &json)?;
    write(&out.join("summary.md"), &summary_markdown(&runs))?;
    Ok(runs)
}

fn write(path: &PathBuf, text: &str) -> Result<(), BoxError> {
    fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()).into())
}

/// The summary table in Markdown.
pub fn summary_markdown(runs: &[RunSummary]) -> String {
    let mut s = String::from(
        "| flight | setup | energy [J] | E / E_ref | RMS pos. err [m] | max pos. err [m] | max att. err [deg] | \
         final alpha [deg] | final mean Omega [(rad/s)^2] | min Omega [(rad/s)^2] | over surface [s] | goal |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let alpha: Vec<String> = r
            .final_alpha_deg
            .iter()
            .map(|a| format!("{a:+.2}"))
            .collect();
        s.push_str(&format!(
            "| {} | {} | {:.4} | {} | {:.4} | {:.4} | {:.3} | {} | {:.1} | {:.1} | {:.2} | {} |\n",
            r.flight,
            r.setup,
            r.energy_j,
            r.energy_ratio_to_reference
                .map_or("-".into(), |x| format!("{x:.4}")),
            r.rms_position_error_m,
            r.max_position_error_m,
            r.max_attitude_error_rad.to_degrees(),
            alpha.join(" "),
            r.final_mean_omega_sq,
            r.min_omega_sq,
            r.time_over_surface_s,
            match (&r.stopped, r.reached_goal) {
                (Some(why), _) => format!("no: {why}"),
                (None, true) => "yes".into(),
                (None, false) => "no".into(),
            },
        ));
    }
    s
}
