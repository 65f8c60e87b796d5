//! Figures of an identification (PNG, via the shared helpers of [`crate::plot`]):
//! `residual_time.png`, the residual per axis over time before and after the effects, and one
//! `effect_<n>_<name>.png` per effect, the residual on the effect's main axis against the
//! effect's own explaining signal (its fitted contribution), before and after.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::Identification;
use super::residual::AXES;
use crate::plot::{Panel, PlotError, draw_figure, draw_scatter, register_fonts};

/// Points drawn at most per series (evenly thinned).
const MAX_POINTS: usize = 4000;

fn thin<T: Copy>(v: &[T]) -> Vec<T> {
    let step = v.len().div_ceil(MAX_POINTS).max(1);
    v.iter().step_by(step).copied().collect()
}

/// Time of each fit point on one axis across logs (logs placed one after the other).
fn point_times(id: &Identification) -> Vec<f64> {
    let mut offsets = vec![0.0; id.signals.len()];
    let mut acc = 0.0;
    for (i, s) in id.signals.iter().enumerate() {
        offsets[i] = acc - s.t.first().copied().unwrap_or(0.0);
        acc += s.t.last().copied().unwrap_or(0.0) - s.t.first().copied().unwrap_or(0.0);
    }
    id.data
        .points
        .iter()
        .map(|p| id.signals[p.log].t[p.k] + offsets[p.log])
        .collect()
}

/// Draws every figure into `dir`; returns their paths.
pub fn draw_all(id: &Identification, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    register_fonts();
    let mut out = Vec::new();
    let times = point_times(id);
    let y = &id.data.y;
    let pred = &id.selection.heldout_prediction;
    let path = dir.join("residual_time.png");
    let err = |p: &Path| {
        let file = p.display().to_string();
        move |message: String| PlotError {
            file: file.clone(),
            message,
        }
    };
    let t_end = times.last().copied().unwrap_or(1.0).max(1e-3);
    let panels: Vec<Panel> = (0..6)
        .map(|a| Panel {
            title: AXES[a],
            y_label: if a < 3 { "N" } else { "N m" },
            series: vec![
                (
                    "nominal".to_string(),
                    thin(
                        &times
                            .iter()
                            .zip(y)
                            .map(|(t, v)| (*t, v[a]))
                            .collect::<Vec<_>>(),
                    ),
                ),
                (
                    "with effects".to_string(),
                    thin(
                        &times
                            .iter()
                            .zip(y.iter().zip(pred))
                            .map(|(t, (v, p))| (*t, v[a] - p[a]))
                            .collect::<Vec<_>>(),
                    ),
                ),
            ],
        })
        .collect();
    draw_figure(
        &path,
        (1100, 1500),
        "residual wrench: nominal model and with the identified effects (held out)",
        &panels,
        t_end,
        &[],
    )?;
    out.push(path);
    for (k, (f, contribution)) in id
        .selection
        .named
        .iter()
        .zip(&id.selection.contributions)
        .enumerate()
    {
        // main axis: where the effect's contribution, in noise units, is largest
        let axis = (0..6)
            .max_by(|a, b| {
                let e = |x: usize| {
                    contribution
                        .iter()
                        .map(|c| (c[x] / id.data.noise_scale[x]).powi(2))
                        .sum::<f64>()
                };
                e(*a).total_cmp(&e(*b))
            })
            .unwrap_or(2);
        let name = f
            .term
            .label()
            .replace([' ', '[', ']', '(', ')', '~', '|', '/'], "_");
        let path = dir.join(format!("effect_{}_{}.png", k + 1, name));
        let e = err(&path);
        let unit = if axis < 3 { "N" } else { "N m" };
        let before: Vec<(f64, f64)> = contribution
            .iter()
            .zip(y)
            .map(|(c, v)| (c[axis], v[axis]))
            .collect();
        let after: Vec<(f64, f64)> = contribution
            .iter()
            .zip(y.iter().zip(pred))
            .map(|(c, (v, p))| (c[axis], v[axis] - p[axis]))
            .collect();
        {
            let root = BitMapBackend::new(&path, (900, 700)).into_drawing_area();
            root.fill(&WHITE).map_err(|x| e(format!("{x:?}")))?;
            draw_scatter(
                &root,
                &format!(
                    "{}: residual {} against the effect",
                    f.term.label(),
                    AXES[axis]
                ),
                &format!(
                    "fitted contribution of the effect to {} [{unit}]",
                    AXES[axis]
                ),
                &format!("residual {} [{unit}]", AXES[axis]),
                &[
                    ("nominal model".into(), thin(&before)),
                    ("with the effects (held out)".into(), thin(&after)),
                ],
            )
            .map_err(&e)?;
            root.present().map_err(|x| e(format!("{x:?}")))?;
        }
        out.push(path);
    }
    Ok(out)
}
