//! Draws every ConSim scenario like the thesis' figures 3.3–3.6: the road (borders black,
//! lane centres grey), the scripted expert's trajectories for several seeds (red, noise on),
//! the NPC's trajectory (blue), and both cars' boxes at a few instants.
//!
//! Run: `cargo run -p consim-core --example draw_scenarios [out_dir]` (default
//! `target/consim-figures`); writes `<scenario>.svg` and `<scenario>.csv` (t, seed, ego and
//! NPC states, actions).

use consim_core::scenario::Scenario;
use consim_core::sim::collision::OrientedBox;
use consim_core::sim::{Expert, ExpertStyle, Step, Trajectory, World};
use plotters::prelude::*;
use std::io::Write;

mod road_plot;
use road_plot::{sample, view};

const SEEDS: u64 = 5;

fn draw(s: Scenario, dir: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let cfg = s.config();
    let style = ExpertStyle::default_for(s);
    let mut runs = Vec::new();
    for seed in 0..SEEDS {
        let mut w = World::new(&cfg).map_err(|e| e.message())?;
        w.reset(seed);
        let start = (*w.ego(), w.npc_state());
        let mut e = Expert::new(&style, seed).map_err(|e| e.message())?;
        let mut t: Trajectory<[Step; 148]> = Trajectory::new();
        t.record_expert(&mut w, &mut e).map_err(|e| e.message())?;
        assert!(!w.collided() && w.completed(), "{s:?} seed {seed}");
        runs.push((seed, start, t.steps().to_vec()));
    }
    let mut csv = std::fs::File::create(dir.join(format!("{}.csv", s.name())))?;
    writeln!(
        csv,
        "seed,t,x,y,heading,speed,steer,accel,npc_x,npc_y,npc_heading,npc_speed"
    )?;
    for (seed, _, steps) in &runs {
        for (t, st) in steps.iter().enumerate() {
            let (e, u, n) = (st.ego, st.action, st.npc);
            writeln!(
                csv,
                "{seed},{},{},{},{},{},{},{},{},{},{},{}",
                t + 1,
                e.x,
                e.y,
                e.heading,
                e.speed,
                u.steer,
                u.accel,
                n.x,
                n.y,
                n.heading,
                n.speed
            )?;
        }
    }

    let ((x0, x1), (y0, y1), size) = view(s);
    let file = dir.join(format!("{}.svg", s.name()));
    let root = SVGBackend::new(&file, (size.0, size.1 + 24)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "{}: road, scripted expert (red, seeds 0..{}), NPC (blue), both cars at t ≈ 0, 4, 8, 12, 14.8 s",
            s.name(),
            SEEDS - 1
        ),
        ("sans-serif", 14),
    )?;
    let mut chart = ChartBuilder::on(&root)
        .margin(8)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let road = cfg.road().map_err(|e| e.message())?;
    for lane in road.lanes() {
        chart.draw_series(LineSeries::new(
            sample(lane),
            RGBColor(170, 170, 170).stroke_width(1),
        ))?;
    }
    for b in road.borders() {
        chart.draw_series(LineSeries::new(sample(b), BLACK.stroke_width(2)))?;
    }
    let len = cfg.vehicle.length;
    let wid = cfg.vehicle.width;
    for (k, (_, start, steps)) in runs.iter().enumerate() {
        let ego: Vec<(f32, f32)> = std::iter::once((start.0.x, start.0.y))
            .chain(steps.iter().map(|st| (st.ego.x, st.ego.y)))
            .collect();
        let npc: Vec<(f32, f32)> = std::iter::once((start.1.x, start.1.y))
            .chain(steps.iter().map(|st| (st.npc.x, st.npc.y)))
            .collect();
        chart.draw_series(LineSeries::new(npc, BLUE.mix(0.6).stroke_width(1)))?;
        chart.draw_series(LineSeries::new(ego, RED.mix(0.8).stroke_width(1)))?;
        if k == 0 {
            for t in [0usize, 40, 80, 120, 147] {
                let (e, n) = if t == 0 {
                    (start.0, start.1)
                } else {
                    (steps[t].ego, steps[t].npc)
                };
                for (st, col) in [(e, RED), (n, BLUE)] {
                    let c = OrientedBox::of_car(&st, len, wid).corners();
                    let poly: Vec<(f32, f32)> = c.iter().map(|p| (p[0], p[1])).collect();
                    chart
                        .draw_series(std::iter::once(Polygon::new(poly, col.mix(0.35).filled())))?;
                }
            }
        }
    }
    root.present()?;
    println!("{}: {} seeds, wrote {}", s.name(), SEEDS, file.display());
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| "target/consim-figures".into());
    std::fs::create_dir_all(&dir)?;
    for s in Scenario::ALL {
        draw(s, &dir)?;
    }
    Ok(())
}
