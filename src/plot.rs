//! PNG figures of a flight, in the layout of thesis figures 5.7-5.18: position, Euler angles,
//! Omega_i and alpha_i over time with the time over the surface shaded; and the energy over time
//! normalised to the reference run. Pure Rust (plotters + an embedded DejaVu font).

use std::path::Path;
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::config::Setup;
use crate::msg::Sample;

#[derive(Debug, thiserror::Error)]
#[error("cannot draw {file}: {message}")]
pub struct PlotError {
    pub file: String,
    pub message: String,
}

const SURFACE_SHADE: RGBColor = RGBColor(120, 200, 120);
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is a compile-time constant; failing to parse it would be a build defect.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Time intervals during which the vehicle is over a surface.
fn surface_spans(samples: &[Sample]) -> Vec<(f64, f64)> {
    let mut spans = Vec::new();
    let mut start = None;
    for s in samples {
        match (start, s.over_surface) {
            (None, true) => start = Some(s.t),
            (Some(t0), false) => {
                spans.push((t0, s.t));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(t0), Some(last)) = (start, samples.last()) {
        spans.push((t0, last.t));
    }
    spans
}

pub(crate) fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3 * (1.0 + hi.abs()));
    (lo - pad, hi + pad)
}

/// One panel of a figure: named series of (t, value) points.
pub(crate) struct Panel<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// Draws a time-series panel from t = 0 to `t_end` with the `spans` shaded.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    t_end: f64,
    spans: &[(f64, f64)],
) -> Result<(), String> {
    let (y0, y1) = range(
        panel
            .series
            .iter()
            .flat_map(|(_, pts)| pts.iter().map(|p| p.1)),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_end, y0..y1)
        .map_err(|e| format!("{e:?}"))?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(panel.y_label)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| format!("{e:?}"))?;
    chart
        .draw_series(
            spans.iter().map(|(a, b)| {
                Rectangle::new([(*a, y0), (*b, y1)], SURFACE_SHADE.mix(0.18).filled())
            }),
        )
        .map_err(|e| format!("{e:?}"))?;
    for (k, (name, pts)) in panel.series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(|e| format!("{e:?}"))?
            .label(name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// The series legend of a chart, in the figures' common style.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .position(position)
        .draw()
        .map_err(|e| format!("{e:?}"))
}

/// Draws a scatter panel: each named series of (x, y) points in its own colour.
pub(crate) fn draw_scatter<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let (x0, x1) = range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)));
    let (y0, y1) = range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| format!("{e:?}"))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| format!("{e:?}"))?;
    for (k, (name, pts)) in series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Circle::new(*p, 2, color.mix(0.5).filled())),
            )
            .map_err(|e| format!("{e:?}"))?
            .label(name.as_str())
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, color.filled()));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)
}

/// Draws `panels` stacked vertically into a PNG of `size` pixels.
pub(crate) fn draw_figure(
    path: &Path,
    size: (u32, u32),
    title: &str,
    panels: &[Panel],
    t_end: f64,
    spans: &[(f64, f64)],
) -> Result<(), PlotError> {
    let err = |message: String| PlotError {
        file: path.display().to_string(),
        message,
    };
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(format!("{e:?}")))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(format!("{e:?}")))?;
    for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        draw_panel(area, panel, t_end, spans).map_err(err)?;
    }
    root.present().map_err(|e| err(format!("{e:?}")))
}

/// Draws the four-panel figure of one run (thesis fig. 5.7-5.15).
pub fn flight_figure(path: &Path, title: &str, samples: &[Sample]) -> Result<(), PlotError> {
    register_fonts();
    let t_end = samples.last().map_or(1.0, |s| s.t).max(1e-3);
    let spans = surface_spans(samples);
    let series =
        |f: &dyn Fn(&Sample) -> f64| samples.iter().map(|s| (s.t, f(s))).collect::<Vec<_>>();
    let panels = [
        Panel {
            title: "position",
            y_label: "m",
            series: vec![
                ("x".into(), series(&|s| s.p.x)),
                ("y".into(), series(&|s| s.p.y)),
                ("z".into(), series(&|s| s.p.z)),
            ],
        },
        Panel {
            title: "orientation (ZYX Euler)",
            y_label: "deg",
            series: vec![
                ("roll".into(), series(&|s| s.euler.x.to_degrees())),
                ("pitch".into(), series(&|s| s.euler.y.to_degrees())),
                ("yaw".into(), series(&|s| s.euler.z.to_degrees())),
            ],
        },
        Panel {
            title: "squared rotor speed Omega_i",
            y_label: "(rad/s)^2",
            series: (0..6)
                .map(|i| (format!("Omega_{}", i + 1), series(&|s| s.omega_sq[i])))
                .collect(),
        },
        Panel {
            title: "tilt angle alpha_i",
            y_label: "deg",
            series: (0..6)
                .map(|i| {
                    (
                        format!("alpha_{}", i + 1),
                        series(&|s| s.alpha[i].to_degrees()),
                    )
                })
                .collect(),
        },
    ];
    draw_figure(path, (1000, 1300), title, &panels, t_end, &spans)
}

/// Energy over time of each setup, normalised to the reference run's final energy
/// (thesis fig. 5.16-5.18).
pub fn energy_figure(
    path: &Path,
    title: &str,
    runs: &[(Setup, &[Sample])],
) -> Result<(), PlotError> {
    register_fonts();
    let reference_end = runs
        .iter()
        .find(|(s, _)| *s == Setup::Reference)
        .and_then(|(_, smp)| smp.last().map(|s| s.energy_j))
        .filter(|e| *e > 0.0)
        .unwrap_or(1.0);
    let t_end = runs
        .iter()
        .filter_map(|(_, s)| s.last().map(|x| x.t))
        .fold(1e-3, f64::max);
    let spans = runs
        .iter()
        .find(|(s, _)| *s == Setup::ExtendedControl)
        .map(|(_, smp)| surface_spans(smp))
        .unwrap_or_default();
    let reference: &[Sample] = runs
        .iter()
        .find(|(s, _)| *s == Setup::Reference)
        .map_or(&[], |(_, smp)| smp);
    let cumulative = Panel {
        title: "energy E(t) / E_reference(end)",
        y_label: "1",
        series: runs
            .iter()
            .map(|(setup, smp)| {
                (
                    setup.name().to_string(),
                    smp.iter()
                        .map(|s| (s.t, s.energy_j / reference_end))
                        .collect(),
                )
            })
            .collect(),
    };
    // The same samples at the same times (one log rate), so the ratio pairs them by index.
    let relative = Panel {
        title: "energy relative to the reference at the same time, E(t) / E_reference(t)",
        y_label: "1",
        series: runs
            .iter()
            .map(|(setup, smp)| {
                let pts = smp
                    .iter()
                    .zip(reference)
                    .filter(|(_, r)| r.energy_j > 0.0)
                    .map(|(s, r)| (s.t, s.energy_j / r.energy_j))
                    .collect();
                (setup.name().to_string(), pts)
            })
            .collect(),
    };
    draw_figure(
        path,
        (1000, 800),
        title,
        &[cumulative, relative],
        t_end,
        &spans,
    )
}
