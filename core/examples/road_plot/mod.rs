//! Drawing helpers shared by the examples that plot on a scenario's road.

use consim_core::road::Path;
use consim_core::scenario::Scenario;

/// Points every 0.5 m along `path` (2..=2000 per piece).
pub fn sample(path: &Path) -> Vec<(f32, f32)> {
    let mut pts = Vec::new();
    for piece in path.pieces() {
        let len = piece.length();
        let n = ((len / 0.5).ceil() as usize).clamp(2, 2000);
        for k in 0..=n {
            let (p, _) = piece.point_at(len * k as f32 / n as f32);
            pts.push((p[0], p[1]));
        }
    }
    pts
}

/// The x and y ranges (m) of a scenario's drawing and its pixel size at equal axes.
pub fn view(s: Scenario) -> ((f32, f32), (f32, f32), (u32, u32)) {
    match s {
        Scenario::Overtaking => ((-10.0, 230.0), (-4.0, 8.0), (1600, 160)),
        Scenario::FourLanes => ((-10.0, 230.0), (-4.0, 16.0), (1600, 200)),
        Scenario::Merge => ((-10.0, 180.0), (-8.0, 4.0), (1600, 160)),
        Scenario::Intersection => ((-60.0, 90.0), (-50.0, 50.0), (900, 600)),
        Scenario::Roundabout => ((-40.0, 35.0), (-32.0, 32.0), (750, 640)),
    }
}
