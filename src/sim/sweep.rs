//! Parameter sweeps for batch engines: a sweep file expands to a numbered list of jobs
//! (parameters x flights x setups x seeds); `--shard i/N` runs the jobs whose number is i mod N,
//! so a Slurm job array or an indexed Kubernetes Job runs a sweep with no scheduler of ours; and
//! [`merge`] joins the shard files into one summary, checking that no job is missing or doubled.
//!
//! ```toml
//! [sweep]
//! name = "kh-study"
//! flights = ["flight1", "flight3"]        # builtin names or mission files
//! setups = ["reference", "extended-control"]
//! seeds = [1, 2]
//! [[sweep.parameter]]
//! key = "controller.k_h_step"             # any dotted configuration key
//! values = [1.0, 3.0, 10.0]
//! ```

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use toml::{Table, Value};

use super::scenario::{Mission, RunSummary, fly};
use crate::config::reader::{Origins, Section};
use crate::config::{ConfigError, ConfigIssue, Setup, as_refs, from_sources};

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// One swept configuration key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Dotted key, e.g. `controller.k_h_step`.
    pub key: String,
    pub values: Vec<Value>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub name: String,
    /// The file it came from (named in configuration errors of its values).
    pub file: String,
    pub flights: Vec<String>,
    pub setups: Vec<Setup>,
    pub seeds: Vec<u64>,
    pub parameters: Vec<Parameter>,
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// 0-based number in the full expansion; stable for a given sweep file.
    pub index: usize,
    pub flight: String,
    pub setup: Setup,
    pub seed: u64,
    /// key -> value (as TOML text) for every swept parameter.
    pub parameters: BTreeMap<String, String>,
}

/// Which part of the jobs this process runs: jobs with `index % count == shard`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("bad shard \"{s}\": expected i/N with 0 <= i < N, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Sweep {
    /// Parses a sweep file, reporting every problem at once.
    pub fn parse(file: &str, text: &str) -> Result<Sweep, ConfigError> {
        let doc: Table = crate::config::parse_toml(file, text)?;
        let origins = Origins::new(file);
        let mut issues = Vec::new();
        let mut s = Section::root(&doc, "sweep", &origins, &mut issues);
        let name = s.string("name");
        let flights = s.string_array("flights");
        let setup_names = s.string_array("setups");
        let mut setups = Vec::new();
        for n in &setup_names {
            match Setup::parse(n) {
                Some(x) => setups.push(x),
                None => s.problem("setups", format!("unknown setup \"{n}\"")),
            }
        }
        let seeds = s.u64_array("seeds");
        let mut parameters = Vec::new();
        for (path, table) in s.table_array("parameter") {
            let mut e = s.element(path, table);
            let key = e.string("key");
            if !key.split('.').all(|part| {
                !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            }) {
                e.problem(
                    "key",
                    format!("\"{key}\" is not a dotted configuration key like controller.k_h_step"),
                );
            }
            let values = e.array("values");
            if values.is_empty() {
                e.problem("values", "needs at least one value");
            }
            e.finish();
            parameters.push(Parameter { key, values });
        }
        for (key, list_empty) in [
            ("flights", flights.is_empty()),
            ("setups", setups.is_empty()),
            ("seeds", seeds.is_empty()),
        ] {
            if list_empty {
                s.problem(key, "needs at least one entry");
            }
        }
        s.finish();
        if doc.keys().any(|k| k != "sweep") {
            issues.push(ConfigIssue {
                file: file.into(),
                key: "(top level)".into(),
                reason: "only a [sweep] section is allowed".into(),
            });
        }
        if !issues.is_empty() {
            return Err(ConfigError::Invalid(issues));
        }
        Ok(Sweep {
            name,
            file: file.to_string(),
            flights,
            setups,
            seeds,
            parameters,
        })
    }

    pub fn load(path: &Path) -> Result<Sweep, ConfigError> {
        let (file, text) = crate::config::read_source(path)?;
        Sweep::parse(&file, &text)
    }

    /// The full expansion, in a fixed order: parameters (first key slowest), flights, setups, seeds.
    pub fn jobs(&self) -> Vec<Job> {
        let mut combos: Vec<BTreeMap<String, String>> = vec![BTreeMap::new()];
        for p in &self.parameters {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    p.values.iter().map(move |v| {
                        let mut c = c.clone();
                        c.insert(p.key.clone(), v.to_string());
                        c
                    })
                })
                .collect();
        }
        let mut jobs = Vec::new();
        for parameters in &combos {
            for flight in &self.flights {
                for &setup in &self.setups {
                    for &seed in &self.seeds {
                        jobs.push(Job {
                            index: jobs.len(),
                            flight: flight.clone(),
                            setup,
                            seed,
                            parameters: parameters.clone(),
                        });
                    }
                }
            }
        }
        jobs
    }
}

/// The configuration overlay of one job, as TOML text with dotted keys: each swept key and the
/// seed. Values were printed by the TOML writer, so they parse back as they were.
fn job_overlay(job: &Job) -> String {
    let mut text = String::new();
    for (key, value) in &job.parameters {
        text.push_str(&format!("{key} = {value}\n"));
    }
    text.push_str(&format!("sim.seed = {}\n", job.seed));
    text
}

/// One job's outcome as stored in a shard file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct JobResult {
    pub job: Job,
    pub summary: Option<serde_json::Value>,
    /// Why the job could not run (e.g. a swept value the configuration refuses).
    pub error: Option<String>,
}

/// A shard file: what one array task ran.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardFile {
    pub sweep: String,
    pub shard: String,
    pub jobs_total: usize,
    pub results: Vec<JobResult>,
}

/// Runs the jobs of `shard` with `base` configuration sources; writes
/// `out/shard-<i>-of-<N>.json` and returns its path.
pub fn run_shard(
    base: &[(String, String)],
    sweep: &Sweep,
    shard: Shard,
    out: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<PathBuf, BoxError> {
    let jobs = sweep.jobs();
    let mine: Vec<&Job> = jobs
        .iter()
        .filter(|j| j.index % shard.count == shard.index)
        .collect();
    let mut results = Vec::new();
    for (k, job) in mine.iter().enumerate() {
        let outcome = run_job(base, sweep, job);
        match &outcome {
            Ok(s) => progress(&format!(
                "[{}/{}] job {} {}/{} seed {} {:?}: energy {:.3} J, RMS error {:.4} m",
                k + 1,
                mine.len(),
                job.index,
                job.flight,
                job.setup,
                job.seed,
                job.parameters,
                s.energy_j,
                s.rms_position_error_m
            )),
            Err(e) => progress(&format!(
                "[{}/{}] job {} failed: {e}",
                k + 1,
                mine.len(),
                job.index
            )),
        }
        results.push(match outcome {
            Ok(s) => JobResult {
                job: (*job).clone(),
                summary: Some(serde_json::to_value(&s)?),
                error: None,
            },
            Err(e) => JobResult {
                job: (*job).clone(),
                summary: None,
                error: Some(e.to_string()),
            },
        });
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let path = out.join(format!("shard-{}-of-{}.json", shard.index, shard.count));
    let file = ShardFile {
        sweep: sweep.name.clone(),
        shard: shard.to_string(),
        jobs_total: jobs.len(),
        results,
    };
    std::fs::write(&path, serde_json::to_string_pretty(&file)?)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

fn run_job(base: &[(String, String)], sweep: &Sweep, job: &Job) -> Result<RunSummary, BoxError> {
    let overlay = job_overlay(job);
    let mut sources = base.to_vec();
    sources.push((sweep.file.clone(), overlay));
    let config = from_sources(&as_refs(&sources))?;
    let missions = Mission::select(&job.flight)?;
    let mission = missions
        .first()
        .ok_or("a sweep job names one flight, not \"all\"")?;
    Ok(fly(&config, mission, job.setup, None)?.summary)
}

/// The merged result of all shards of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Merged {
    pub sweep: String,
    pub jobs_total: usize,
    pub results: Vec<JobResult>,
    /// Job numbers no shard file contains.
    pub missing: Vec<usize>,
    pub failed: Vec<usize>,
}

/// Merges every `shard-*.json` under `dir`; writes `dir/summary.json` and `dir/summary.md`.
pub fn merge(dir: &Path) -> Result<Merged, BoxError> {
    let mut shards = Vec::new();
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    for entry in entries {
        let path = entry?.path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_string();
        if name.starts_with("shard-") && name.ends_with(".json") {
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let shard: ShardFile = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a shard file: {e}", path.display()))?;
            shards.push((path, shard));
        }
    }
    let (first_path, first) = shards
        .first()
        .ok_or_else(|| format!("no shard-*.json files in {}", dir.display()))?;
    let mut by_index: BTreeMap<usize, JobResult> = BTreeMap::new();
    for (path, shard) in &shards {
        if shard.sweep != first.sweep || shard.jobs_total != first.jobs_total {
            return Err(format!(
                "{} belongs to sweep \"{}\" ({} jobs), {} to \"{}\" ({} jobs)",
                path.display(),
                shard.sweep,
                shard.jobs_total,
                first_path.display(),
                first.sweep,
                first.jobs_total
            )
            .into());
        }
        for r in &shard.results {
            if by_index.insert(r.job.index, r.clone()).is_some() {
                return Err(format!(
                    "job {} appears in more than one shard file (was a shard run twice?)",
                    r.job.index
                )
                .into());
            }
        }
    }
    let missing = (0..first.jobs_total)
        .filter(|i| !by_index.contains_key(i))
        .collect();
    let results: Vec<JobResult> = by_index.into_values().collect();
    let failed = results
        .iter()
        .filter(|r| r.error.is_some())
        .map(|r| r.job.index)
        .collect();
    let merged = Merged {
        sweep: first.sweep.clone(),
        jobs_total: first.jobs_total,
        results,
        missing,
        failed,
    };
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&merged)?,
    )?;
    std::fs::write(dir.join("summary.md"), merged_markdown(&merged))?;
    Ok(merged)
}

fn merged_markdown(m: &Merged) -> String {
    let mut s = format!(
        "# Sweep {}\n\n{} jobs, {} present, {} missing, {} failed.\n\n| job | flight | setup | seed | parameters | energy [J] | RMS pos. err [m] | goal |\n|---|---|---|---|---|---|---|---|\n",
        m.sweep,
        m.jobs_total,
        m.results.len(),
        m.missing.len(),
        m.failed.len()
    );
    for r in &m.results {
        let params: Vec<String> = r
            .job
            .parameters
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        let (energy, rms, goal) = match (&r.summary, &r.error) {
            (Some(v), _) => (
                format!("{:.4}", v["energy_j"].as_f64().unwrap_or(f64::NAN)),
                format!(
                    "{:.4}",
                    v["rms_position_error_m"].as_f64().unwrap_or(f64::NAN)
                ),
                v["reached_goal"].to_string(),
            ),
            (None, Some(e)) => (format!("error: {e}"), "-".into(), "-".into()),
            (None, None) => ("-".into(), "-".into(), "-".into()),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.job.index,
            r.job.flight,
            r.job.setup,
            r.job.seed,
            params.join(" "),
            energy,
            rms,
            goal
        ));
    }
    if !m.missing.is_empty() {
        s.push_str(&format!("\nMissing jobs: {:?}\n", m.missing));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const SWEEP: &str = "[sweep]\nname = \"t\"\nflights = [\"flight3\"]\nsetups = [\"reference\", \"extended-control\"]\nseeds = [1, 2]\n\
                         [[sweep.parameter]]\nkey = \"controller.k_h_step\"\nvalues = [1.0, 3.0, 10.0]\n";

    #[test]
    fn expands_to_the_cartesian_product_in_a_fixed_order() {
        let s = Sweep::parse("s.toml", SWEEP).unwrap();
        let jobs = s.jobs();
        assert_eq!(jobs.len(), 3 * 2 * 2);
        assert_eq!(jobs[0].parameters["controller.k_h_step"], "1.0");
        assert_eq!((jobs[1].setup, jobs[1].seed), (Setup::Reference, 2));
        assert_eq!(jobs[4].parameters["controller.k_h_step"], "3.0");
        assert!(jobs.iter().enumerate().all(|(i, j)| j.index == i));
    }

    #[test]
    fn shards_partition_the_jobs() {
        let jobs = Sweep::parse("s.toml", SWEEP).unwrap().jobs();
        let mut seen = vec![0; jobs.len()];
        for i in 0..5 {
            for j in jobs.iter().filter(|j| j.index % 5 == i) {
                seen[j.index] += 1;
            }
        }
        assert!(seen.iter().all(|n| *n == 1));
        assert_eq!(
            "2/5".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 5 }
        );
        assert!(
            "5/5".parse::<Shard>().is_err()
                && "1/0".parse::<Shard>().is_err()
                && "x".parse::<Shard>().is_err()
        );
    }

    #[test]
    fn the_job_overlay_is_a_valid_config_with_the_value_and_seed() {
        let jobs = Sweep::parse("s.toml", SWEEP).unwrap().jobs();
        let overlay = job_overlay(&jobs[5]);
        let c = from_sources(&[("s.toml", overlay.as_str())]).unwrap();
        assert_eq!(c.controller.k_h_step, 3.0);
        assert_eq!(c.sim.seed, 2);
    }

    #[test]
    fn bad_sweeps_are_reported_whole() {
        let err = Sweep::parse(
            "b.toml",
            "[sweep]\nname = \"b\"\nflights = []\nsetups = [\"fast\"]\nseeds = [1]\ncolour = 1\n",
        )
        .unwrap_err();
        let msg = err.to_string();
        for needle in [
            "b.toml: sweep.flights: needs at least one entry",
            "unknown setup \"fast\"",
            "b.toml: sweep.colour: unknown key",
        ] {
            assert!(msg.contains(needle), "{needle} in {msg}");
        }
    }
}
