//! Experiment runner of thesis chapter 6: scenarios × methods × acquisition × segmentation
//! mode × seeds, with CSV and SVG plots (figures 1.1, 5.3, 6.1, 6.2, 6.5, 6.6).
//!
//! ```text
//! cargo run --release -p consim-core --example experiment -- [--quick] [--out DIR]
//!     [--seeds N] [--iterations N] [--samples N] [--candidates N] [--scenario NAME|all]
//!     [--bits --seed S --acquisition ig|vr --segmentation joint|thesis]
//! ```
//! Full run: 5 scenarios × {ig, vr} × {joint, thesis} × 20 seeds × 40 iterations. `--quick`:
//! 5 scenarios × ig × joint × 4 seeds × 20 iterations. Results go to a temporary folder next
//! to `--out` (default `results/`) that is renamed to `--out` only when everything is written.
//! `--bits` prints one run's curves in the machine-readable form of `consim_demo --bits`.
mod active;

use active::{Method, Point, RunConfig, METHODS};
use consim_core::query::Acquisition;
use consim_core::scenario::Scenario;
use consim_core::segment::PairMode;
use consim_core::sim::World;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const SCENARIOS: [Scenario; 5] = [
    Scenario::Overtaking,
    Scenario::FourLanes,
    Scenario::Merge,
    Scenario::Intersection,
    Scenario::Roundabout,
];

struct Args {
    quick: bool,
    out: PathBuf,
    seeds: usize,
    iterations: usize,
    samples: usize,
    candidates: usize,
    scenarios: Vec<Scenario>,
    bits: bool,
    synth: bool,
    seed: u64,
    acq: Vec<Acquisition>,
    modes: Vec<PairMode>,
    user_gamma: f32,
}

fn scenario_by_name(s: &str) -> Option<Scenario> {
    SCENARIOS.iter().copied().find(|c| c.name() == s)
}

fn acq_name(a: Acquisition) -> &'static str {
    match a {
        Acquisition::VolumeRemoval => "vr",
        _ => "ig",
    }
}
fn mode_name(m: PairMode) -> &'static str {
    match m {
        PairMode::ThesisRule => "thesis",
        _ => "joint",
    }
}

fn count(v: Option<String>, flag: &str, min: usize) -> Result<usize, String> {
    let v = v.ok_or(format!("{flag} needs a value"))?;
    let n: i64 = v
        .parse()
        .map_err(|_| format!("{flag}: not an integer: {v}"))?;
    if n < min as i64 {
        return Err(format!("{flag}: must be at least {min}, got {n}"));
    }
    Ok(n as usize)
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        quick: false,
        out: PathBuf::from("results"),
        seeds: 20,
        iterations: 80,
        samples: 256,
        candidates: 16,
        scenarios: SCENARIOS.to_vec(),
        bits: false,
        synth: false,
        seed: 0,
        acq: vec![Acquisition::InformationGain, Acquisition::VolumeRemoval],
        modes: vec![PairMode::Joint, PairMode::ThesisRule],
        user_gamma: 1.0,
    };
    let mut it = std::env::args().skip(1);
    let (mut seeds, mut iters) = (None, None);
    while let Some(f) = it.next() {
        match f.as_str() {
            "--quick" => a.quick = true,
            "--bits" => a.bits = true,
            "--queries" => {
                let s = it.next().ok_or("--queries needs candidates or synth")?;
                a.synth = match s.as_str() {
                    "candidates" => false,
                    "synth" => true,
                    _ => return Err(format!("unknown query source '{s}' (candidates, synth)")),
                };
            }
            "--out" => a.out = PathBuf::from(it.next().ok_or("--out needs a folder")?),
            "--seeds" => seeds = Some(count(it.next(), "--seeds", 1)?),
            "--iterations" => iters = Some(count(it.next(), "--iterations", 1)?),
            "--samples" => a.samples = count(it.next(), "--samples", 2)?,
            "--candidates" => a.candidates = count(it.next(), "--candidates", 2)?,
            "--seed" => a.seed = count(it.next(), "--seed", 0)? as u64,
            "--scenario" => {
                let s = it.next().ok_or("--scenario needs a name")?;
                a.scenarios = if s == "all" {
                    SCENARIOS.to_vec()
                } else {
                    vec![scenario_by_name(&s).ok_or(format!(
                        "unknown scenario '{s}' (overtaking, four_lanes, merge, intersection, roundabout, all)"
                    ))?]
                };
            }
            "--acquisition" => {
                let s = it.next().ok_or("--acquisition needs ig or vr")?;
                a.acq = vec![match s.as_str() {
                    "ig" => Acquisition::InformationGain,
                    "vr" => Acquisition::VolumeRemoval,
                    _ => return Err(format!("unknown acquisition '{s}' (ig, vr)")),
                }];
            }
            "--segmentation" => {
                let s = it.next().ok_or("--segmentation needs joint or thesis")?;
                a.modes = vec![match s.as_str() {
                    "joint" => PairMode::Joint,
                    "thesis" => PairMode::ThesisRule,
                    _ => return Err(format!("unknown segmentation '{s}' (joint, thesis)")),
                }];
            }
            "--user-gamma" => {
                let v = it.next().ok_or("--user-gamma needs a value in (0, 1]")?;
                let g: f32 = v
                    .parse()
                    .map_err(|_| format!("--user-gamma: not a number: {v}"))?;
                if !(g > 0.0 && g <= 1.0) {
                    return Err(format!("--user-gamma: must be in (0, 1], got {v}"));
                }
                a.user_gamma = g;
            }
            "-h" | "--help" => return Err("usage: experiment [--quick] [--out DIR] [--seeds N] [--iterations N] [--samples N] [--candidates N] [--scenario NAME|all] [--acquisition ig|vr] [--segmentation joint|thesis] [--queries candidates|synth] [--user-gamma G] [--bits --seed S]".into()),
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    if a.quick {
        a.seeds = 4;
        a.iterations = 20;
        a.acq.truncate(1);
        a.modes.truncate(1);
    }
    if let Some(s) = seeds {
        a.seeds = s;
    }
    if let Some(n) = iters {
        a.iterations = n;
    }
    Ok(a)
}

fn main() {
    match real_main() {
        Ok(()) => {}
        Err(e) => {
            eprintln!("experiment: error: {e}");
            std::process::exit(2);
        }
    }
}

/// A drawn query: states of A and B, NPC states, segment ends, chosen segment.
type Pair = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>, Option<usize>);

/// Results of one configuration (scenario, acquisition, mode) over seeds.
struct Group {
    scenario: Scenario,
    acq: Acquisition,
    mode: PairMode,
    /// `[seed][method][iteration]`.
    curves: Vec<Vec<Vec<Point>>>,
    /// Per method: samples at the snapshot iterations of seed 0.
    snapshots: Vec<Vec<(usize, Vec<f32>)>>,
    /// Seed 0's first query of the selective method: states A, B, NPC of A, ends, chosen.
    pair: Option<Pair>,
    /// Mean wall time of one iteration per method (s).
    secs: f64,
}

const SNAPS: [usize; 4] = [0, 5, 10, 20];

fn real_main() -> Result<(), String> {
    let a = parse()?;
    if a.bits {
        let cfg = RunConfig {
            scenario: a.scenarios[0],
            seed: a.seed,
            iterations: a.iterations,
            samples: a.samples,
            candidates: a.candidates,
            acquisition: a.acq[0],
            mode: a.modes[0],
            synth: a.synth,
            user_gamma: a.user_gamma,
        };
        let curves = active::run(&cfg, |_| {})?;
        for it in 0..=a.iterations {
            for (m, c) in METHODS.iter().zip(&curves) {
                println!("{}", active::bits_line(it, *m, &c[it]));
            }
        }
        return Ok(());
    }
    // Output: a fresh temporary folder next to the target, renamed at the end.
    let parent = match a.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = a
        .out
        .file_name()
        .ok_or("--out: not a folder name")?
        .to_string_lossy()
        .to_string();
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::create_dir_all(tmp.join("img")).map_err(|e| {
        format!(
            "cannot create output folder next to {}: {e}",
            a.out.display()
        )
    })?;
    let r = run_all(&a, &tmp);
    if let Err(e) = r {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if a.out.exists() {
        std::fs::remove_dir_all(&a.out)
            .map_err(|e| format!("cannot replace {}: {e}", a.out.display()))?;
    }
    std::fs::rename(&tmp, &a.out).map_err(|e| {
        let _ = std::fs::remove_dir_all(&tmp);
        format!("cannot move results to {}: {e}", a.out.display())
    })?;
    eprintln!("results in {}", a.out.display());
    Ok(())
}

fn run_all(a: &Args, dir: &Path) -> Result<(), String> {
    let start = Instant::now();
    let total = a.scenarios.len() * a.acq.len() * a.modes.len() * a.seeds;
    let mut done = 0;
    let mut groups = Vec::new();
    for &scenario in &a.scenarios {
        for &acq in &a.acq {
            for &mode in &a.modes {
                let mut g = Group {
                    scenario,
                    acq,
                    mode,
                    curves: vec![],
                    snapshots: vec![vec![]; 3],
                    pair: None,
                    secs: 0.0,
                };
                let t0 = Instant::now();
                for seed in a.seed..a.seed + a.seeds as u64 {
                    let cfg = RunConfig {
                        scenario,
                        seed,
                        iterations: a.iterations,
                        samples: a.samples,
                        candidates: a.candidates,
                        acquisition: acq,
                        mode,
                        synth: a.synth,
                        user_gamma: a.user_gamma,
                    };
                    let (snaps, pair) = (&mut g.snapshots, &mut g.pair);
                    let curves = active::run(&cfg, |s| {
                        if seed != a.seed {
                            return;
                        }
                        let k = METHODS.iter().position(|m| *m == s.method).unwrap_or(0);
                        if SNAPS.contains(&s.iteration) {
                            snaps[k].push((s.iteration, s.samples.to_vec()));
                        }
                        if s.iteration == 1 && s.method == Method::Selective {
                            *pair = Some((
                                s.a.states.clone(),
                                s.b.states.clone(),
                                s.a.npc.clone(),
                                s.ends.to_vec(),
                                s.chosen,
                            ));
                        }
                    })?;
                    g.curves.push(curves);
                    done += 1;
                    let el = start.elapsed().as_secs_f64();
                    eprint!(
                        "\r[{:<30}] {done}/{total} runs, {:.0} s elapsed, ~{:.0} s left   ",
                        "#".repeat(30 * done / total),
                        el,
                        el / done as f64 * (total - done) as f64
                    );
                }
                g.secs = t0.elapsed().as_secs_f64() / (a.seeds * a.iterations) as f64;
                groups.push(g);
            }
        }
    }
    eprintln!();
    write_csv(&groups, dir)?;
    write_summary(&groups, a, start.elapsed().as_secs_f64(), dir)?;
    for g in &groups {
        plot_goodness(g, dir)?;
        if g.acq == a.acq[0] && g.mode == a.modes[0] {
            plot_scatter(g, dir)?;
            plot_pair(g, dir)?;
        }
    }
    Ok(())
}

fn tag(g: &Group) -> String {
    format!(
        "{}_{}_{}",
        g.scenario.name(),
        acq_name(g.acq),
        mode_name(g.mode)
    )
}

fn write_csv(groups: &[Group], dir: &Path) -> Result<(), String> {
    let mut s = String::from(
        "scenario,acquisition,segmentation,seed,method,iteration,m,alignment,answers\n",
    );
    for g in groups {
        for (seed, c) in g.curves.iter().enumerate() {
            for (k, m) in METHODS.iter().enumerate() {
                for (it, p) in c[k].iter().enumerate() {
                    let _ = writeln!(
                        s,
                        "{},{},{},{seed},{},{it},{},{},{}",
                        g.scenario.name(),
                        acq_name(g.acq),
                        mode_name(g.mode),
                        m.name(),
                        p.m,
                        p.align,
                        p.answers
                    );
                }
            }
        }
    }
    std::fs::write(dir.join("curves.csv"), s).map_err(|e| format!("write curves.csv: {e}"))
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

fn write_summary(groups: &[Group], a: &Args, wall: f64, dir: &Path) -> Result<(), String> {
    let mut s = format!(
        "seeds {}, iterations {}, samples {}, candidates {}, queries {}, user γ {}, wall time {:.1} s\n\n",
        a.seeds,
        a.iterations,
        a.samples,
        a.candidates,
        if a.synth { "synthesised" } else { "candidate set" },
        a.user_gamma,
        wall
    );
    s.push_str("| scenario | acq | seg | method | reached m≥0.9 | queries to m≥0.9 (mean ± sd; unreached counted as N+1) | answers to m≥0.9 (mean over reached) | m@10 | m@20 | m@40 | m@80 | ms/iteration of the method | ms/iteration incl. candidates (all 3) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for g in groups {
        for (k, m) in METHODS.iter().enumerate() {
            let mut q = vec![];
            let mut ans = vec![];
            let mut reached = 0;
            for c in &g.curves {
                match active::queries_to(&c[k], 0.9) {
                    Some(i) => {
                        reached += 1;
                        q.push(i as f64);
                        ans.push(c[k][i].answers as f64);
                    }
                    None => q.push((a.iterations + 1) as f64),
                }
            }
            let (qm, qs) = mean_sd(&q);
            let (am, _) = mean_sd(&ans);
            let at = |i: usize| -> String {
                if i > a.iterations {
                    return "–".into();
                }
                let v: Vec<f64> = g.curves.iter().map(|c| c[k][i].m as f64).collect();
                let (mm, ss) = mean_sd(&v);
                format!("{mm:.3} ± {ss:.3}")
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {}/{} | {:.1} ± {:.1} | {} | {} | {} | {} | {} | {:.2} | {:.2} |",
                g.scenario.name(),
                acq_name(g.acq),
                mode_name(g.mode),
                m.name(),
                reached,
                g.curves.len(),
                qm,
                qs,
                if ans.is_empty() {
                    "–".to_string()
                } else {
                    format!("{am:.1}")
                },
                at(10),
                at(20),
                at(40),
                at(80),
                1e3 * g.curves.iter().map(|c| c[k].iter().map(|p| p.secs).sum::<f64>()).sum::<f64>()
                    / (g.curves.len() * a.iterations).max(1) as f64,
                1e3 * g.secs
            );
        }
    }
    std::fs::write(dir.join("summary.md"), s).map_err(|e| format!("write summary.md: {e}"))
}

const COLORS: [RGBColor; 3] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 100, 200),
    RGBColor(20, 150, 60),
];

fn perr<E: std::fmt::Debug>(e: E) -> String {
    format!("plot: {e:?}")
}

fn plot_goodness(g: &Group, dir: &Path) -> Result<(), String> {
    let path = dir.join("img").join(format!("goodness_{}.svg", tag(g)));
    let root = SVGBackend::new(&path, (640, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let n = g.curves.first().map_or(0, |c| c[0].len());
    let mut ch = ChartBuilder::on(&root)
        .caption(
            format!(
                "m vs queries: {} ({}, {}), {} seeds",
                g.scenario.name(),
                acq_name(g.acq),
                mode_name(g.mode),
                g.curves.len()
            ),
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(0f32..(n.max(2) - 1) as f32, -0.5f32..1.0f32)
        .map_err(perr)?;
    ch.configure_mesh()
        .x_desc("queries")
        .y_desc("m")
        .draw()
        .map_err(perr)?;
    for (k, m) in METHODS.iter().enumerate() {
        let mut mean = vec![];
        let mut lo = vec![];
        let mut hi = vec![];
        for i in 0..n {
            let v: Vec<f64> = g.curves.iter().map(|c| c[k][i].m as f64).collect();
            let (mm, ss) = mean_sd(&v);
            mean.push((i as f32, mm as f32));
            lo.push((i as f32, (mm - ss) as f32));
            hi.push((i as f32, (mm + ss) as f32));
        }
        let mut band = lo.clone();
        band.extend(hi.iter().rev());
        ch.draw_series(std::iter::once(Polygon::new(band, COLORS[k].mix(0.15))))
            .map_err(perr)?;
        ch.draw_series(LineSeries::new(mean, COLORS[k].stroke_width(2)))
            .map_err(perr)?
            .label(format!("{} (mean ± sd)", m.name()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], COLORS[k]));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(perr)?;
    root.present().map_err(perr)
}

fn plot_scatter(g: &Group, dir: &Path) -> Result<(), String> {
    let path = dir.join("img").join(format!("scatter_{}.svg", tag(g)));
    let snaps_n = g.snapshots[0].len().max(1);
    let root = SVGBackend::new(&path, (220 * snaps_n as u32, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let rows = root.split_evenly((2, snaps_n));
    let methods = [0usize, 2usize];
    let (fx, fy) = (2usize, 4usize);
    for (r, &k) in methods.iter().enumerate() {
        for (c, (it, samples)) in g.snapshots[k].iter().enumerate() {
            let area = &rows[r * snaps_n + c];
            let mut ch = ChartBuilder::on(area)
                .caption(
                    format!("{} it {}", METHODS[k].name(), it),
                    ("sans-serif", 13),
                )
                .margin(5)
                .x_label_area_size(20)
                .y_label_area_size(25)
                .build_cartesian_2d(-1f32..1f32, -1f32..1f32)
                .map_err(perr)?;
            ch.configure_mesh()
                .x_desc("w_speed")
                .y_desc("w_collision")
                .x_labels(3)
                .y_labels(3)
                .draw()
                .map_err(perr)?;
            ch.draw_series(
                samples
                    .chunks_exact(5)
                    .map(|w| Circle::new((w[fx], w[fy]), 1, COLORS[k].mix(0.5).filled())),
            )
            .map_err(perr)?;
            ch.draw_series(std::iter::once(Cross::new(
                (
                    active::W_TRUE[fx] / norm(&active::W_TRUE),
                    active::W_TRUE[fy] / norm(&active::W_TRUE),
                ),
                5,
                BLACK.stroke_width(2),
            )))
            .map_err(perr)?;
        }
    }
    root.present().map_err(perr)
}

fn norm(w: &[f32]) -> f32 {
    w.iter().map(|x| x * x).sum::<f32>().sqrt()
}

const SEG_COLORS: [RGBColor; 8] = [
    RGBColor(228, 26, 28),
    RGBColor(55, 126, 184),
    RGBColor(77, 175, 74),
    RGBColor(152, 78, 163),
    RGBColor(255, 127, 0),
    RGBColor(166, 86, 40),
    RGBColor(247, 129, 191),
    RGBColor(80, 80, 80),
];

fn plot_pair(g: &Group, dir: &Path) -> Result<(), String> {
    let Some((sa, sb, npc, ends, chosen)) = &g.pair else {
        return Ok(());
    };
    let path = dir.join("img").join(format!("pair_{}.svg", tag(g)));
    let root = SVGBackend::new(&path, (800, 360)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let all: Vec<f32> = sa
        .iter()
        .chain(sb.iter())
        .chain(npc.iter())
        .copied()
        .collect();
    let xs: Vec<f32> = all.chunks_exact(4).map(|s| s[0]).collect();
    let ys: Vec<f32> = all.chunks_exact(4).map(|s| s[1]).collect();
    let (x0, x1) = (
        xs.iter().cloned().fold(f32::MAX, f32::min),
        xs.iter().cloned().fold(f32::MIN, f32::max),
    );
    let (y0, y1) = (
        ys.iter().cloned().fold(f32::MAX, f32::min),
        ys.iter().cloned().fold(f32::MIN, f32::max),
    );
    let cap = match chosen {
        Some(c) => format!(
            "{}: first query pair, segments coloured, chosen segment {c} (thick)",
            g.scenario.name()
        ),
        None => format!("{}: first query pair, segments coloured", g.scenario.name()),
    };
    let mut ch = ChartBuilder::on(&root)
        .caption(cap, ("sans-serif", 14))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d((x0 - 2.0)..(x1 + 2.0), (y0 - 3.0)..(y1 + 3.0))
        .map_err(perr)?;
    ch.configure_mesh()
        .light_line_style(WHITE)
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(perr)?;
    // The road (figures 1.1, 5.3): borders solid, lane centres dashed, sampled every 0.5 m
    // and clipped to the plotted window.
    let world = World::new(&g.scenario.config()).map_err(|e| format!("world: {e:?}"))?;
    let road = world.road();
    let (wx, wy) = ((x0 - 2.0)..(x1 + 2.0), (y0 - 3.0)..(y1 + 3.0));
    for (paths, colour, dashed) in [
        (road.borders(), RGBColor(60, 60, 60), false),
        (road.lanes(), RGBColor(140, 140, 140), true),
    ] {
        for path in paths {
            let n = ((path.length() / 0.5) as usize).min(20_000);
            let mut run: Vec<(f32, f32)> = Vec::new();
            for i in 0..=n {
                let (p, _) = path.point_at(i as f32 * 0.5);
                let inside = wx.contains(&p[0]) && wy.contains(&p[1]);
                // Dashes: 3 m drawn, 3 m left out.
                let gap = dashed && (i / 6) % 2 == 1;
                if inside && !gap {
                    run.push((p[0], p[1]));
                } else if !run.is_empty() {
                    ch.draw_series(LineSeries::new(std::mem::take(&mut run), colour))
                        .map_err(perr)?;
                }
            }
            if !run.is_empty() {
                ch.draw_series(LineSeries::new(run, colour)).map_err(perr)?;
            }
        }
    }
    ch.draw_series(LineSeries::new(
        npc.chunks_exact(4).map(|s| (s[0], s[1])),
        RGBColor(170, 170, 170).stroke_width(3),
    ))
    .map_err(perr)?
    .label("NPC (with A)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], RGBColor(170, 170, 170)));
    for (traj, width, marker) in [(sa, 2u32, "A"), (sb, 1u32, "B")] {
        let mut start = 0usize;
        for (k, &e) in ends.iter().enumerate() {
            let e = (e as usize).min(traj.len() / 4);
            let w = if *chosen == Some(k) { width + 3 } else { width };
            let pts: Vec<(f32, f32)> = traj[4 * start..4 * e]
                .chunks_exact(4)
                .map(|s| (s[0], s[1]))
                .collect();
            ch.draw_series(LineSeries::new(pts, SEG_COLORS[k % 8].stroke_width(w)))
                .map_err(perr)?;
            start = e.saturating_sub(1);
        }
        if traj.len() >= 4 {
            ch.draw_series(std::iter::once(Text::new(
                marker.to_string(),
                (traj[0], traj[1] + 0.8),
                ("sans-serif", 14),
            )))
            .map_err(perr)?;
        }
    }
    ch.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(perr)?;
    root.present().map_err(perr)
}
