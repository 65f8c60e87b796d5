//! Instructions per physics + control step, counted by callgrind: a figure that, unlike wall
//! time on a shared machine, does not drift from day to day. Hardware counters are not used
//! because virtual machines often do not expose them.
//!
//! The count is the difference of two runs of `tiltsim bench --fleet 1 --no-instructions`
//! under `valgrind --tool=callgrind`, one of [`SHORT_S`] and one of [`LONG_S`] simulated
//! seconds, over the steps between: start-up, configuration, the warm-up and the fleet run are
//! the same in both and cancel, what remains is the single vehicle's steps from 2 s to 4 s of
//! its flight (mid-move over the table's edge) with its flight log at the log rate.

use std::path::PathBuf;
use std::process::Command;

/// Simulated seconds of the shorter and the longer run.
pub const SHORT_S: f64 = 2.0;
pub const LONG_S: f64 = 4.0;

/// Instructions per step (with the log at its rate), or why they could not be counted.
pub fn instructions_per_step(
    config_files: &[PathBuf],
    physics_rate_hz: u64,
) -> Result<f64, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let collected = |seconds: f64| -> Result<u64, String> {
        let mut cmd = Command::new("valgrind");
        cmd.args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
            .arg(&exe);
        for f in config_files {
            cmd.arg("--config").arg(f);
        }
        cmd.args(["bench", "--no-instructions", "--fleet", "1", "--seconds"])
            .arg(seconds.to_string());
        let out = cmd
            .output()
            .map_err(|e| format!("cannot run valgrind (is it installed?): {e}"))?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() {
            return Err(format!(
                "valgrind failed ({}): {}",
                out.status,
                stderr.lines().last().unwrap_or("")
            ));
        }
        parse_collected(&stderr).ok_or_else(|| "no \"Collected\" line in callgrind's output".into())
    };
    let (short, long) = (collected(SHORT_S)?, collected(LONG_S)?);
    let steps = (LONG_S - SHORT_S) * physics_rate_hz as f64;
    Ok(long.saturating_sub(short) as f64 / steps)
}

/// The event count of callgrind's `==pid== Collected : N` line.
fn parse_collected(stderr: &str) -> Option<u64> {
    stderr
        .lines()
        .find_map(|l| l.split_once("Collected :"))
        .and_then(|(_, n)| n.trim().replace(',', "").parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_callgrinds_total() {
        let err = "==1== Events    : Ir\n==1== Collected : 71494923\n==1==\n==1== I   refs:      71,494,923\n";
        assert_eq!(parse_collected(err), Some(71_494_923));
        assert_eq!(parse_collected("no such line"), None);
        assert_eq!(parse_collected("==1== Collected : lots"), None);
    }
}
