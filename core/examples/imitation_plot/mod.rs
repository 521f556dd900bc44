//! Figures 4.3–4.14 of thesis chapter 4 for one seed of the imitation loop: per chosen
//! iteration, one SVG with (top) the policy's ConSim episodes (blue) against the expert's
//! demonstrations (red) on the road at equal axes (figures 4.4/4.8/4.12), (middle) the
//! policy's actions against the expert's over time (4.5/4.9/4.13) and (bottom) per state
//! dimension the model's predicted mean ± 2 sd for that policy (green) against the expert
//! distribution's mean ± 2 sd (red, eq. 4.7) (4.6/4.10/4.14).

use crate::road_plot::{sample, view};
use consim_core::bnn::mlp::MlpShape;
use consim_core::imitation::{IterationReport, ReportSink};
use consim_core::rollout::{InputScale, Policy};
use consim_core::scenario::Scenario;
use plotters::prelude::*;
use std::collections::BTreeMap;

/// The loop's sink: keeps every report and, for the chosen measurements, the policy
/// measured, its ConSim episodes and the model's prediction for it.
pub struct Figures {
    /// All `iterations + 1` reports.
    pub reports: Vec<IterationReport>,
    chosen: Vec<usize>,
    /// Measurement → (policy parameters, episodes `E × (H + 1) × D`).
    pub measured: BTreeMap<usize, (Vec<f32>, Vec<f32>)>,
    /// Measurement → the model's predicted (means, covariances) of its policy.
    pub predicted: BTreeMap<usize, (Vec<f32>, Vec<f32>)>,
}

impl Figures {
    /// A sink of `n` reports capturing the measurements in `chosen`.
    pub fn new(n: usize, chosen: Vec<usize>) -> Self {
        Figures {
            reports: vec![IterationReport::default(); n],
            chosen,
            measured: BTreeMap::new(),
            predicted: BTreeMap::new(),
        }
    }
}

impl ReportSink for Figures {
    fn capacity(&self) -> usize {
        self.reports.len()
    }
    fn record(&mut self, i: usize, report: IterationReport) {
        if let Some(r) = self.reports.get_mut(i) {
            *r = report;
        }
    }
    fn measured(&mut self, i: usize, params: &[f32], episodes: &[f32]) {
        if self.chosen.contains(&i) {
            self.measured
                .insert(i, (params.to_vec(), episodes.to_vec()));
        }
    }
    fn predicted(&mut self, i: usize, means: &[f32], covs: &[f32]) {
        // Optimised at iteration i, the policy is measured as i + 1.
        if self.chosen.contains(&(i + 1)) {
            self.predicted
                .insert(i + 1, (means.to_vec(), covs.to_vec()));
        }
    }
}

/// What a figure is drawn from besides the sink.
pub struct Context<'a> {
    pub scenario: Scenario,
    pub seed: u64,
    /// The configuration in words (for the title).
    pub config: String,
    /// Inserted in the file names after the scenario (e.g. `_reward-learned`).
    pub tag: &'static str,
    /// Demonstrations `N × (H + 1) × D` and their actions `N × H × 2`.
    pub demos: &'a [f32],
    pub demo_actions: &'a [f32],
    /// Expert moments eq. 4.7.
    pub expert_means: &'a [f32],
    pub expert_covs: &'a [f32],
    pub shape: MlpShape,
    pub scale: InputScale<'a>,
    pub low: [f32; 2],
    pub high: [f32; 2],
    pub h: usize,
    pub d: usize,
    pub dt: f32,
}

const STATE_NAMES: [&str; 6] = ["x (m)", "y (m)", "θ (rad)", "v (m/s)", "npc 1", "npc 2"];

fn state_name(s: Scenario, i: usize) -> &'static str {
    match (s, i) {
        (Scenario::Roundabout, 4) => "d_npc (m)",
        (_, 4) => "y_npc (m)",
        _ => STATE_NAMES.get(i).copied().unwrap_or("?"),
    }
}

/// The deterministic policy's action for observation `x` (input scaled by `scale`).
pub fn policy_action(policy: &Policy, scale: &InputScale, x: &[f32]) -> [f32; 2] {
    let s: Vec<f32> = x
        .iter()
        .zip(scale.mean.iter().zip(scale.std))
        .map(|(v, (m, sd))| (v - m) / sd)
        .collect();
    let mut acts = vec![0.0; policy.shape().act_total()];
    let mut u = [0.0f32; 2];
    policy.act(&s, 1, None, &mut acts, &mut u).expect("act");
    u
}

/// The deterministic policy's actions at every step `0..H` of one episode's states.
fn actions_of(c: &Context, params: &[f32], ep: &[f32]) -> Vec<[f32; 2]> {
    let policy = Policy::new(c.shape, params, &c.low, &c.high).expect("policy");
    ep.chunks_exact(c.d)
        .take(c.h)
        .map(|x| policy_action(&policy, &c.scale, x))
        .collect()
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
type Res = Result<(), Box<dyn std::error::Error>>;
/// Points `(t, mean, sd)` of a band and its colour.
type Band = (Vec<(f32, f32, f32)>, RGBAColor);

/// Lines over time in one panel, each `(points, colour)`; `band` draws mean ± 2 sd areas.
fn time_panel(
    area: &Area,
    caption: &str,
    lines: &[(Vec<(f32, f32)>, RGBAColor)],
    bands: &[Band],
) -> Res {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for (pts, _) in lines {
        for p in pts {
            lo = lo.min(p.1);
            hi = hi.max(p.1);
        }
    }
    for (pts, _) in bands {
        for p in pts {
            lo = lo.min(p.1 - 2.0 * p.2);
            hi = hi.max(p.1 + 2.0 * p.2);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Ok(());
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    let t1 = lines
        .iter()
        .flat_map(|l| l.0.iter().map(|p| p.0))
        .chain(bands.iter().flat_map(|b| b.0.iter().map(|p| p.0)))
        .fold(0.0f32, f32::max);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 13))
        .margin(6)
        .x_label_area_size(22)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0f32..t1.max(0.1), (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .light_line_style(WHITE)
        .draw()?;
    for (pts, col) in bands {
        let upper = pts.iter().map(|p| (p.0, p.1 + 2.0 * p.2));
        let lower: Vec<(f32, f32)> = pts.iter().rev().map(|p| (p.0, p.1 - 2.0 * p.2)).collect();
        let poly: Vec<(f32, f32)> = upper.chain(lower).collect();
        chart.draw_series(std::iter::once(Polygon::new(poly, col.mix(0.25).filled())))?;
        chart.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0, p.1)),
            col.stroke_width(2),
        ))?;
    }
    for (pts, col) in lines {
        chart.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(1)))?;
    }
    Ok(())
}

/// Writes `dir/imitation_<scenario><tag>_seed<seed>_it<i>.svg` for every captured measurement.
pub fn draw(fig: &Figures, c: &Context, dir: &std::path::Path) -> Res {
    let (h, d, dt) = (c.h, c.d, c.dt);
    let red = RGBColor(200, 30, 30).to_rgba();
    let blue = RGBColor(30, 60, 200).to_rgba();
    let green = RGBColor(20, 140, 40).to_rgba();
    let n_demo = c.demos.len() / ((h + 1) * d);
    for (&i, (params, episodes)) in &fig.measured {
        let rep = fig.reports.get(i).copied().unwrap_or_default();
        let file = dir.join(format!(
            "imitation_{}{}_seed{}_it{}.svg",
            c.scenario.name(),
            c.tag,
            c.seed,
            i
        ));
        let ((x0, x1), (y0, y1), size) = view(c.scenario);
        let road_h = size.1.max(160);
        let width = 1600u32;
        let panel = 210u32;
        let state_rows = d.div_ceil(3) as u32;
        let total = 30 + road_h + panel + state_rows * panel;
        let root = SVGBackend::new(&file, (width, total)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(
            &format!(
                "{} seed {} iteration {} of {}: KL(env) {:.3e}, position error {:.1} m, {} / {} episodes completed, {} collided — {}",
                c.scenario.name(),
                c.seed,
                i,
                fig.reports.len() - 1,
                rep.kl_env,
                rep.position_error,
                rep.completed,
                episodes.len() / ((h + 1) * d),
                rep.collided,
                c.config
            ),
            ("sans-serif", 13),
        )?;
        let (top, rest) = root.split_vertically(road_h);
        let (mid, bottom) = rest.split_vertically(panel);
        // Road: policy episodes (blue) vs demonstrations (red).
        let top = if size.0 < width {
            top.split_horizontally(size.0).0
        } else {
            top
        };
        let mut chart = ChartBuilder::on(&top)
            .margin(6)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let road = c.scenario.config().road().map_err(|e| e.message())?;
        for lane in road.lanes() {
            chart.draw_series(LineSeries::new(
                sample(lane),
                RGBColor(170, 170, 170).stroke_width(1),
            ))?;
        }
        for b in road.borders() {
            chart.draw_series(LineSeries::new(sample(b), BLACK.stroke_width(2)))?;
        }
        for (set, col) in [(c.demos, red), (episodes.as_slice(), blue)] {
            for ep in set.chunks_exact((h + 1) * d) {
                let pts = ep.chunks_exact(d).map(|x| (x[0], x[1]));
                chart.draw_series(LineSeries::new(pts, col.mix(0.7).stroke_width(1)))?;
            }
        }
        // Actions: policy (blue, per episode) vs expert (red, per demonstration).
        let halves = mid.split_evenly((1, 2));
        for (k, (area, name)) in halves
            .iter()
            .zip(["steering (rad)", "acceleration (m/s²)"])
            .enumerate()
        {
            let mut lines = Vec::new();
            for a in c.demo_actions.chunks_exact(h * 2).take(n_demo) {
                let pts = a
                    .chunks_exact(2)
                    .enumerate()
                    .map(|(t, u)| (t as f32 * dt, u[k]));
                lines.push((pts.collect(), red.mix(0.5)));
            }
            for ep in episodes.chunks_exact((h + 1) * d) {
                let acts = actions_of(c, params, ep);
                let pts = acts.iter().enumerate().map(|(t, u)| (t as f32 * dt, u[k]));
                lines.push((pts.collect(), blue.mix(0.7)));
            }
            time_panel(
                area,
                &format!("{name}: policy in ConSim (blue) vs expert (red)"),
                &lines,
                &[],
            )?;
        }
        // States: model prediction ± 2 sd (green) vs expert ± 2 sd (red).
        let cells = bottom.split_evenly((state_rows as usize, 3));
        for (j, area) in cells.iter().enumerate().take(d) {
            let band = |m: &[f32], cv: &[f32]| -> Vec<(f32, f32, f32)> {
                (0..=h)
                    .map(|t| {
                        (
                            t as f32 * dt,
                            m[t * d + j],
                            cv[(t * d + j) * d + j].max(0.0).sqrt(),
                        )
                    })
                    .collect()
            };
            let mut bands = vec![(band(c.expert_means, c.expert_covs), red)];
            let caption = match fig.predicted.get(&i) {
                Some((m, cv)) => {
                    bands.push((band(m, cv), green));
                    format!(
                        "{}: model prediction ±2 sd (green) vs expert ±2 sd (red)",
                        state_name(c.scenario, j)
                    )
                }
                None => format!(
                    "{}: expert ±2 sd (no model prediction for the initial policy)",
                    state_name(c.scenario, j)
                ),
            };
            time_panel(area, &caption, &[], &bands)?;
        }
        root.present()?;
        println!("wrote {}", file.display());
    }
    Ok(())
}

/// Figure 6.4's comparison: per seed and as mean ± s.e. over seeds, the true return of the
/// policy from the learned reward (blue), from `w_true` (green) and of the scripted expert
/// (red). `runs`: `(seed, learned?, policy return, expert return)`.
pub fn draw_returns(runs: &[(u64, bool, f64, f64)], config: &str, file: &std::path::Path) -> Res {
    let mut seeds: Vec<u64> = runs.iter().map(|r| r.0).collect();
    seeds.dedup();
    let pick = |learned: Option<bool>| -> Vec<f64> {
        seeds
            .iter()
            .map(|s| {
                runs.iter()
                    .find(|r| r.0 == *s && learned.is_none_or(|l| r.1 == l))
                    .map(|r| if learned.is_some() { r.2 } else { r.3 })
                    .unwrap_or(f64::NAN)
            })
            .collect()
    };
    let groups = [
        (
            pick(Some(true)),
            RGBColor(30, 60, 200),
            "policy from learned ŵ",
        ),
        (
            pick(Some(false)),
            RGBColor(20, 140, 40),
            "policy from w_true",
        ),
        (pick(None), RGBColor(200, 30, 30), "scripted expert"),
    ];
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        (m, sd / n.sqrt())
    };
    let all: Vec<f64> = groups.iter().flat_map(|g| g.0.iter().copied()).collect();
    let lo = all.iter().copied().fold(0.0f64, f64::min) * 1.15;
    let hi = all.iter().copied().fold(0.0f64, f64::max) * 1.6;
    let root = SVGBackend::new(file, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = seeds.len() + 1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("true return Σ w_true·φ (mean of 10 ConSim episodes) — {config}"),
            ("sans-serif", 14),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0f64..n as f64, lo..hi)?;
    let labels: Vec<String> = seeds
        .iter()
        .map(|s| format!("seed {s}"))
        .chain(std::iter::once("mean ± s.e.".to_string()))
        .collect();
    chart.configure_mesh().x_labels(0).disable_x_mesh().draw()?;
    chart.draw_series(
        labels
            .iter()
            .enumerate()
            .map(|(i, l)| Text::new(l.clone(), (i as f64 + 0.35, lo), ("sans-serif", 13))),
    )?;
    for (k, (vals, col, name)) in groups.iter().enumerate() {
        let x0 = |i: usize| i as f64 + 0.15 + 0.23 * k as f64;
        let (m, se) = stats(vals);
        let bars = vals
            .iter()
            .copied()
            .chain(std::iter::once(m))
            .enumerate()
            .map(|(i, v)| Rectangle::new([(x0(i), 0.0), (x0(i) + 0.2, v)], col.filled()));
        chart
            .draw_series(bars)?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], col.filled()));
        let xm = x0(seeds.len()) + 0.1;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(xm, m - se), (xm, m + se)],
            BLACK.stroke_width(2),
        )))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperMiddle)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    println!("wrote {}", file.display());
    Ok(())
}
