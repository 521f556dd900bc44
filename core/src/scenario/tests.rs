//! Tests of the presets: their roads (distances checked by hand, fast paths against the
//! reference formulation of the road queries), routes, starts and configurations.

use super::*;
use crate::road::{wrap_angle, Piece, Projection, RoadQuery};
use crate::Error;
use core::f32::consts::{FRAC_PI_2, PI};

fn build(s: Scenario, g: &Geometry) -> Result<Road> {
    g.validate()?;
    let mut road = Road::BLANK;
    (s.preset().road)(g, &mut road)?;
    Ok(road)
}

fn road(s: Scenario) -> Road {
    build(s, &Geometry::DEFAULT).unwrap()
}

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn ids_round_trip() {
    for s in Scenario::ALL {
        assert_eq!(Scenario::from_u32(s as u32), Some(s));
        assert!(s.config().validate().is_ok(), "{s:?}");
        assert_eq!(s.config().horizon, 148);
    }
    assert_eq!(Scenario::from_u32(5), None);
    assert_eq!(Scenario::from_u32(u32::MAX), None);
    for o in [
        Observation::NpcY,
        Observation::NpcDistance,
        Observation::NpcXY,
    ] {
        assert_eq!(Observation::from_u32(o as u32), Some(o));
    }
    assert_eq!(Observation::from_u32(3), None);
}

#[test]
fn starts_are_on_their_routes_and_roads() {
    for s in Scenario::ALL {
        let c = s.config();
        let road = c.road().unwrap();
        let ego = c.ego_route().unwrap().project(c.ego_start.position());
        assert!(ego.distance < 1e-4, "{s:?}");
        assert!(road.query(c.ego_start.position()).on_road);
        let (p, _) = c.npc_route().unwrap().point_at(c.npc_start);
        assert!(road.query(p).on_road, "{s:?} {p:?}");
    }
}

#[test]
fn invalid_configs_rejected() {
    let base = Scenario::Merge.config();
    let mut c = base;
    c.horizon = 0;
    assert_eq!(c.validate(), Err(Error::InvalidArgument));
    let mut c = base;
    c.npc_speed = -1.0;
    assert_eq!(c.validate(), Err(Error::InvalidArgument));
    let mut c = base;
    c.ego_start.x = f32::NAN;
    assert_eq!(c.validate(), Err(Error::NonFinite));
    let mut c = base;
    c.npc_position_jitter = f32::INFINITY;
    assert_eq!(c.validate(), Err(Error::InvalidArgument));
}

#[test]
fn straight_roads() {
    for (s, n) in [(Scenario::Overtaking, 2), (Scenario::FourLanes, 4)] {
        let r = road(s);
        let top = 4.0 * n as f32 - 2.0;
        for &(x, y) in &[(0.0f32, 0.3f32), (100.0, 5.1), (250.0, -1.0), (10.0, 9.0)] {
            let q = r.query([x, y]);
            assert!(close(q.border[0], (y + 2.0).abs(), 1e-4));
            assert!(close(q.border[1], (top - y).abs(), 1e-4));
            // Nearest lane centre by brute force over y = 0, 4, ...
            let want = (0..n)
                .map(|i| (y - 4.0 * i as f32).abs())
                .fold(f32::MAX, f32::min);
            assert!(close(q.lane.distance, want, 1e-4), "{s:?} {y}");
            assert!(close(q.direction(), 0.0, 1e-6));
            assert_eq!(q.on_road, (-2.0..=top).contains(&y));
        }
        let q = r.query([0.0, 5.0]);
        assert!(close(q.lane.lateral, 1.0, 1e-5));
        assert_eq!(q.lane_index, 1);
    }
}

#[test]
fn merge_road() {
    let r = road(Scenario::Merge);
    // Before the taper: lower border at y = −6.
    let q = r.query([0.0, -3.0]);
    assert!(close(q.border[1], 3.0, 1e-4));
    assert!(close(q.border[0], 5.0, 1e-4));
    assert!(close(q.lane.distance, 1.0, 1e-4));
    assert_eq!(q.lane_index, 1);
    // Halfway along the taper the lower border is at y = −4 (line from (60,−6) to (120,−2)),
    // distance measured perpendicular to the slope 4/60.
    let q = r.query([90.0, -3.0]);
    let slope = (4.0f32 / 60.0).atan();
    assert!(
        close(q.border[1], 1.0 * slope.cos(), 1e-3),
        "{}",
        q.border[1]
    );
    assert!(close(q.direction(), slope, 1e-4) && q.lane_index == 1);
    // After the merge: one lane, border at −2.
    let q = r.query([200.0, -1.5]);
    assert!(close(q.border[1], 0.5, 1e-4));
    assert!(close(q.lane.distance, 1.5, 1e-4));
    assert!(q.on_road);
    assert!(!r.query([200.0, -3.0]).on_road);
    assert!(r.query([30.0, -5.5]).on_road);
}

#[test]
fn intersection_road() {
    let r = road(Scenario::Intersection);
    // Corner kerbs are L-shapes at (±4, ±4).
    let q = r.query([-20.0, -2.0]);
    assert!(close(q.border[0], 2.0, 1e-4));
    assert!(close(q.border[3], 6.0, 1e-4));
    assert!(close(q.lane.distance, 0.0, 1e-4));
    assert!(close(q.direction(), 0.0, 1e-6));
    // Inside the box the east–west lanes decide the direction.
    let q = r.query([1.5, -1.0]);
    assert!(q.on_road && close(q.direction(), 0.0, 1e-6));
    // Distance to a corner point: (6, −7) → SE corner (4, −4) along both legs: x-leg is
    // the line x = 4 for y ≤ −4, distance 2.
    let q = r.query([6.0, -7.0]);
    assert!(close(q.border[1], 2.0, 1e-4));
    assert!(!q.on_road);
    let q = r.query([5.0, 5.0]);
    assert!(close(q.border[2], 1.0, 1e-4));
    assert!(!q.on_road);
    // North arm: northbound lane at x = 2.
    let q = r.query([2.5, 30.0]);
    assert!(close(q.lane.distance, 0.5, 1e-4) && close(q.direction(), FRAC_PI_2, 1e-5));
}

#[test]
fn roundabout_road() {
    let r = road(Scenario::Roundabout);
    // On the ring: island border r = 14, outer border r = 22 on the east side.
    for k in 0..16 {
        let a = -1.2 + k as f32 * 0.15; // east half, away from the entry/exit
        let rho = 18.7f32;
        let p = [rho * a.cos(), rho * a.sin()];
        let q = r.query(p);
        assert!(close(q.border[0], rho - 14.0, 1e-3));
        assert!(close(q.border[1], 22.0 - rho, 1e-3));
        assert!(close(
            q.lane.distance,
            (rho - 20.0).abs().min((rho - 16.0).abs()),
            1e-3
        ));
        // Counter-clockwise direction: angle + π/2.
        assert!(close(
            wrap_angle(q.direction() - (a + FRAC_PI_2)),
            0.0,
            1e-4
        ));
        assert!(q.on_road);
    }
    // West of the ring between entry and exit roads: off the road.
    let q = r.query([-30.0, 0.0]);
    assert!(!q.on_road);
    assert!(close(q.border[2], 8.0, 1e-3), "{}", q.border[2]);
    // On the entry road.
    let q = r.query([-40.0, -20.5]);
    assert!(q.on_road && close(q.direction(), 0.0, 1e-6));
    assert!(close(q.border[1], 1.5, 1e-4) && close(q.border[2], 2.5, 1e-4));
    // On the exit road.
    let q = r.query([-40.0, 20.0]);
    assert!(q.on_road && close(wrap_angle(q.direction() - PI), 0.0, 1e-5));
}

fn query_bits(q: &RoadQuery) -> [u32; 24] {
    let mut out = [0u32; 24];
    let l = &q.lane;
    let vals = q
        .border
        .iter()
        .copied()
        .chain(q.border_closest.iter().flatten().copied())
        .chain([l.distance, l.lateral, l.s, l.heading])
        .chain(l.closest)
        .chain(l.heading_grad);
    for (o, v) in out.iter_mut().zip(vals) {
        *o = v.to_bits();
    }
    out
}

/// Query points for the bit-identity tests: uniform over the road's area and beyond,
/// concentrated near the lanes (Gaussian offsets around points of each path), special
/// points (piece ends, arc centres, the origin, ±0) and huge coordinates.
fn test_points(r: &Road, rng: &mut crate::rng::Rng, n: usize) -> std::vec::Vec<[f32; 2]> {
    let mut pts = std::vec::Vec::new();
    for path in r.borders().iter().chain(r.lanes()) {
        for piece in path.pieces() {
            let (a, _) = piece.point_at(0.0);
            let (b, _) = piece.point_at(piece.length());
            pts.push(a);
            pts.push(b);
            if let Piece::Arc { centre, .. } = *piece {
                pts.push(centre);
            }
        }
    }
    for &p in &[
        [0.0f32, 0.0],
        [-0.0, -0.0],
        [1.0e6, -1.0e6],
        [-1.0e6, 3.0],
        [3.0e38, -3.0e38],
    ] {
        pts.push(p);
    }
    let paths: std::vec::Vec<&Path> = r.borders().iter().chain(r.lanes()).collect();
    for k in 0..n {
        let p = match k % 3 {
            0 => [rng.uniform_in(-120.0, 600.0), rng.uniform_in(-150.0, 150.0)],
            1 => [rng.uniform_in(-60.0, 60.0), rng.uniform_in(-60.0, 60.0)],
            _ => {
                let path = paths[k % paths.len()];
                let s = rng.uniform_in(-5.0, path.length() + 5.0);
                let (c, _) = path.point_at(s);
                let sd = [0.01f32, 0.5, 3.0][(k / 3) % 3];
                [c[0] + sd * rng.normal(), c[1] + sd * rng.normal()]
            }
        };
        pts.push(p);
    }
    pts
}

/// The fast paths of `Path::project`, `Path::nearest` and `Road::query` return exactly
/// the bits of the old formulation ([`reference`]) for every scenario's road (default and
/// randomised geometry) and for a path mixing lines and partial arcs.
#[test]
fn fast_paths_bit_identical_to_reference() {
    let mut rng = crate::rng::Rng::from_seed(11);
    let mut roads = std::vec::Vec::new();
    for s in Scenario::ALL {
        roads.push(road(s));
        for _ in 0..3 {
            let mut g = Geometry::DEFAULT;
            g.lane_width = rng.uniform_in(2.0, 10.0);
            g.ring_radius = 2.0 * g.lane_width + rng.uniform_in(0.0, 30.0);
            g.merge_start = rng.uniform_in(0.0, 100.0);
            g.merge_end = g.merge_start + rng.uniform_in(1.0, 100.0);
            g.arm_length = rng.uniform_in(1.0, 150.0);
            roads.push(build(s, &g).unwrap());
        }
    }
    let mixed = Path::new(&[
        Piece::line([-30.0, -20.0], [0.0, -20.0]),
        Piece::arc([0.0, 0.0], 20.0, -FRAC_PI_2, PI),
        Piece::arc([3.0, 1.0], 7.0, 2.0, -4.5),
    ])
    .unwrap();
    let ring = Path::circle([1.0, -2.0], 9.0, 0.7).unwrap();
    roads.push(
        Road::new(
            &[mixed, ring],
            &[mixed, ring, road(Scenario::Merge).lanes()[1]],
            4.0,
        )
        .unwrap(),
    );
    let mut checked = 0;
    for r in &roads {
        for p in test_points(r, &mut rng, 20_000) {
            let (q, want) = (r.query(p), crate::road::reference::road_query(r, p));
            assert_eq!(query_bits(&q), query_bits(&want), "{p:?}");
            assert_eq!(
                (q.nearest_border, q.lane_index, q.on_road),
                (want.nearest_border, want.lane_index, want.on_road)
            );
            for path in r.borders().iter().chain(r.lanes()) {
                let (a, b) = (
                    path.project(p),
                    crate::road::reference::path_project(path, p),
                );
                let bits = |x: Projection| {
                    [
                        x.distance,
                        x.lateral,
                        x.s,
                        x.heading,
                        x.closest[0],
                        x.closest[1],
                        x.heading_grad[0],
                        x.heading_grad[1],
                    ]
                    .map(f32::to_bits)
                };
                assert_eq!(bits(a), bits(b), "{p:?}");
                let (a, b) = (
                    path.nearest(p),
                    crate::road::reference::path_nearest(path, p),
                );
                assert_eq!(
                    [a.0, a.1[0], a.1[1]].map(f32::to_bits),
                    [b.0, b.1[0], b.1[1]].map(f32::to_bits)
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 20 * 20_000);
}

#[test]
fn bad_geometry_rejected() {
    let mut g = Geometry::DEFAULT;
    g.lane_width = f32::NAN;
    assert_eq!(build(Scenario::Merge, &g), Err(Error::InvalidArgument));
    let mut g = Geometry::DEFAULT;
    g.merge_end = g.merge_start;
    assert_eq!(g.validate(), Err(Error::InvalidArgument));
}
