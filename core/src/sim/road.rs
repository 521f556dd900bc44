//! Road geometry of ConSim's scenarios (thesis section 3.1, figures 3.1–3.6).
//!
//! A road is a fixed set of **lane-centre paths** (each with a direction of travel) and
//! **border paths**; a path is a chain of at most [`MAX_PIECES`] pieces (line segments and
//! circular arcs). For any point the road answers ([`Road::query`]): the distance to each
//! border, the nearest lane centre (distance, signed lateral offset, arc length) and the road
//! direction there (the travel direction of the nearest lane, in rad), and whether the point
//! is on the road (within half a lane width of some lane centre). All distances are in metres.
//!
//! The five geometries (built by [`Road::build`], dimensions from
//! [`Geometry`]), x to the east, y to the north, right-hand traffic:
//! - **Overtaking**: two lanes along +x at y = 0 (right) and y = w; borders y = −w/2, 3w/2.
//! - **FourLanes**: four lanes along +x at y = 0, w, 2w, 3w; borders y = −w/2, 7w/2.
//! - **Merge**: a main lane at y = 0 and a merging lane at y = −w that ends: it runs
//!   straight up to `merge_start`, then tapers linearly into the main lane, meeting it at
//!   `merge_end`. The lower border follows the taper.
//! - **Intersection**: an east–west road (lanes y = −w/2 eastbound, y = +w/2 westbound)
//!   crossing a north–south road (x = +w/2 northbound, x = −w/2 southbound) in a w·2 × w·2
//!   box at the origin; the four corner kerbs are the borders. Inside the box only the
//!   east–west lanes count as lanes (the ego's road direction stays defined).
//! - **Roundabout**: a two-lane ring turning counter-clockwise around the origin (lane
//!   centres at radius R and R − w, island border at R − 3w/2, outer border at R + w/2), an
//!   entry lane from the west at y = −R meeting the ring tangentially at (0, −R), and an exit
//!   lane leaving it tangentially at (0, R) towards the west.

use crate::{Error, Result};
use libm::{atan2f, cosf, floorf, sinf, sqrtf};

use super::scenario::Scenario;
use core::f32::consts::{FRAC_PI_2, PI, TAU};

/// Largest number of pieces of one path.
pub const MAX_PIECES: usize = 3;
/// Largest number of border paths of a road.
pub const MAX_BORDERS: usize = 4;
/// Largest number of lane-centre paths of a road.
pub const MAX_LANES: usize = 6;

/// Angle wrapped to `(−π, π]`.
#[inline]
pub fn wrap_angle(a: f32) -> f32 {
    let w = a - TAU * floorf((a + PI) / TAU);
    // floorf maps a + π = TAU·k exactly to −π; move that end to +π.
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// One piece of a path: a line segment or a circular arc, traversed in a fixed direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// Segment from `a` along the unit direction `dir` for `len` metres.
    Line {
        /// Start point (m).
        a: [f32; 2],
        /// Unit direction of travel.
        dir: [f32; 2],
        /// Length (m), > 0.
        len: f32,
        /// Direction of travel (rad), `atan2(dir.y, dir.x)`.
        heading: f32,
    },
    /// Arc of `radius` around `centre`, starting at polar angle `start` (rad) and sweeping
    /// `sweep` rad (positive = counter-clockwise, |sweep| ≤ 2π; 2π is a full circle).
    Arc {
        /// Centre (m).
        centre: [f32; 2],
        /// Radius (m), > 0.
        radius: f32,
        /// Polar angle of the start point (rad).
        start: f32,
        /// Signed swept angle (rad).
        sweep: f32,
        /// Unit vectors from the centre to the start and to the end point (precomputed by
        /// [`Piece::arc`], so distance queries need no `atan2`).
        ends: [[f32; 2]; 2],
    },
}

/// The closest point of a path to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Euclidean distance from the query point to the path (m), ≥ 0.
    pub distance: f32,
    /// Signed offset (m): positive if the point lies to the left of the travel direction.
    pub lateral: f32,
    /// Arc length of the closest point from the start of the path (m).
    pub s: f32,
    /// Travel direction of the path at the closest point (rad).
    pub heading: f32,
    /// Closest point of the path (m).
    pub closest: [f32; 2],
    /// Gradient of `heading` with respect to the query point (rad/m): non-zero only on the
    /// interior of an arc (used by analytic feature gradients).
    pub heading_grad: [f32; 2],
}

impl Piece {
    /// The segment from `a` to `b` (`a ≠ b`).
    pub fn line(a: [f32; 2], b: [f32; 2]) -> Piece {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = sqrtf(dx * dx + dy * dy);
        let inv = if len > 0.0 { 1.0 / len } else { 0.0 };
        Piece::Line {
            a,
            dir: [dx * inv, dy * inv],
            len,
            heading: atan2f(dy, dx),
        }
    }

    /// An arc (see [`Piece::Arc`]).
    pub fn arc(centre: [f32; 2], radius: f32, start: f32, sweep: f32) -> Piece {
        let (s0, c0) = libm::sincosf(start);
        let (s1, c1) = libm::sincosf(start + sweep);
        Piece::Arc {
            centre,
            radius,
            start,
            sweep,
            ends: [[c0, s0], [c1, s1]],
        }
    }

    /// Length (m).
    pub fn length(&self) -> f32 {
        match *self {
            Piece::Line { len, .. } => len,
            Piece::Arc { radius, sweep, .. } => radius * sweep.abs(),
        }
    }

    /// Point (m) and travel direction (rad) at arc length `s` from the start; `s` outside
    /// `[0, length]` extends the end tangents (lines) or the circle (arcs).
    pub fn point_at(&self, s: f32) -> ([f32; 2], f32) {
        match *self {
            Piece::Line {
                a, dir, heading, ..
            } => ([a[0] + s * dir[0], a[1] + s * dir[1]], heading),
            Piece::Arc {
                centre,
                radius,
                start,
                sweep,
                ..
            } => {
                let sign = if sweep >= 0.0 { 1.0 } else { -1.0 };
                let ang = start + sign * s / radius;
                (
                    [
                        centre[0] + radius * cosf(ang),
                        centre[1] + radius * sinf(ang),
                    ],
                    ang + sign * FRAC_PI_2,
                )
            }
        }
    }

    /// Squared distance from `p` to the piece and the closest point, without the direction
    /// (cheap: no transcendental function except for partial arcs).
    #[inline]
    fn nearest(&self, p: [f32; 2]) -> (f32, [f32; 2]) {
        match *self {
            Piece::Line { a, dir, len, .. } => {
                let t = super::clamp_to((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1], 0.0, len);
                let c = [a[0] + t * dir[0], a[1] + t * dir[1]];
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                (dx * dx + dy * dy, c)
            }
            Piece::Arc {
                centre,
                radius,
                sweep,
                ..
            } if sweep.abs() >= TAU => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let rho = sqrtf(dx * dx + dy * dy);
                let c = if rho > 0.0 {
                    [centre[0] + radius * dx / rho, centre[1] + radius * dy / rho]
                } else {
                    [centre[0] + radius, centre[1]]
                };
                let d = rho - radius;
                (d * d, c)
            }
            Piece::Arc {
                centre,
                radius,
                sweep,
                ends,
                ..
            } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let rho = sqrtf(dx * dx + dy * dy);
                // Is the direction (dx, dy) within the swept sector? Cross products with the
                // end directions (counter-clockwise sweep; a clockwise one is mirrored).
                let sign = if sweep >= 0.0 { 1.0 } else { -1.0 };
                let [u0, u1] = ends;
                let c0 = sign * (u0[0] * dy - u0[1] * dx);
                let c1 = sign * (dx * u1[1] - dy * u1[0]);
                let inside = if sweep.abs() <= PI {
                    c0 >= 0.0 && c1 >= 0.0
                } else {
                    c0 >= 0.0 || c1 >= 0.0
                };
                if inside && rho > 0.0 {
                    let d = rho - radius;
                    (
                        d * d,
                        [centre[0] + radius * dx / rho, centre[1] + radius * dy / rho],
                    )
                } else {
                    let e0 = [centre[0] + radius * u0[0], centre[1] + radius * u0[1]];
                    let e1 = [centre[0] + radius * u1[0], centre[1] + radius * u1[1]];
                    let d0 = (p[0] - e0[0]) * (p[0] - e0[0]) + (p[1] - e0[1]) * (p[1] - e0[1]);
                    let d1 = (p[0] - e1[0]) * (p[0] - e1[0]) + (p[1] - e1[1]) * (p[1] - e1[1]);
                    if d0 <= d1 {
                        (d0, e0)
                    } else {
                        (d1, e1)
                    }
                }
            }
        }
    }

    /// Closest point of the piece to `p`: `(distance, local arc length, closest point,
    /// direction, direction gradient)`.
    fn project(&self, p: [f32; 2]) -> (f32, f32, [f32; 2], f32, [f32; 2]) {
        match *self {
            Piece::Line {
                a,
                dir,
                len,
                heading,
            } => {
                let t = super::clamp_to((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1], 0.0, len);
                let c = [a[0] + t * dir[0], a[1] + t * dir[1]];
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                (sqrtf(dx * dx + dy * dy), t, c, heading, [0.0, 0.0])
            }
            Piece::Arc {
                centre,
                radius,
                start,
                sweep,
                ..
            } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let rho2 = dx * dx + dy * dy;
                let rho = sqrtf(rho2);
                let phi = atan2f(dy, dx);
                let sign = if sweep >= 0.0 { 1.0 } else { -1.0 };
                let span = sweep.abs();
                let rel = {
                    let r = sign * (phi - start);
                    r - TAU * floorf(r / TAU)
                };
                if rel <= span || span >= TAU {
                    let (c, s) = (cosf(phi), sinf(phi));
                    let closest = [centre[0] + radius * c, centre[1] + radius * s];
                    let grad = if rho2 > 0.0 {
                        [-dy / rho2, dx / rho2]
                    } else {
                        [0.0, 0.0]
                    };
                    (
                        (rho - radius).abs(),
                        radius * rel,
                        closest,
                        phi + sign * FRAC_PI_2,
                        grad,
                    )
                } else {
                    // Beyond either end: the nearer end point.
                    let (p0, h0) = self.point_at(0.0);
                    let (p1, h1) = self.point_at(radius * span);
                    let d0 = (p[0] - p0[0]) * (p[0] - p0[0]) + (p[1] - p0[1]) * (p[1] - p0[1]);
                    let d1 = (p[0] - p1[0]) * (p[0] - p1[0]) + (p[1] - p1[1]) * (p[1] - p1[1]);
                    if d0 <= d1 {
                        (sqrtf(d0), 0.0, p0, h0, [0.0, 0.0])
                    } else {
                        (sqrtf(d1), radius * span, p1, h1, [0.0, 0.0])
                    }
                }
            }
        }
    }
}

/// Of the nearest point on a one-line path: the clamped local arc length (m) and the cached
/// `(cos, sin)` of the line's heading.
type LineHit = (f32, [f32; 2]);

/// Arc length (m) of the pieces before piece `i`, summed in order (as [`Path::project`]).
#[inline]
fn offset_before(pieces: &[Piece], i: usize) -> f32 {
    pieces.iter().take(i).map(Piece::length).sum()
}

/// A chain of pieces with a direction of travel (a lane centre, a border or a route).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    pieces: [Piece; MAX_PIECES],
    /// `(cosf(heading), sinf(heading))` of each line piece (`(1, 0)` for arcs), computed once
    /// by [`Path::new`]: a line's direction is constant, so [`Path::project`] needs no
    /// `cosf`/`sinf` call for its lateral offset (same bits as calling them per query).
    line_trig: [[f32; 2]; MAX_PIECES],
    count: u8,
    closed: bool,
}

impl Path {
    /// An open path of the given pieces (at most [`MAX_PIECES`], each of positive length).
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] for more than [`MAX_PIECES`] pieces,
    /// [`Error::InvalidArgument`] for none or for a piece of zero or non-finite length.
    pub fn new(pieces: &[Piece]) -> Result<Path> {
        if pieces.len() > MAX_PIECES {
            return Err(Error::CapacityExceeded);
        }
        if pieces.is_empty()
            || pieces
                .iter()
                .any(|p| !(p.length() > 0.0 && p.length().is_finite()))
        {
            return Err(Error::InvalidArgument);
        }
        let mut all = [pieces[0]; MAX_PIECES];
        all[..pieces.len()].copy_from_slice(pieces);
        let mut line_trig = [[1.0, 0.0]; MAX_PIECES];
        for (t, piece) in line_trig.iter_mut().zip(&all) {
            if let Piece::Line { heading, .. } = *piece {
                *t = [cosf(heading), sinf(heading)];
            }
        }
        Ok(Path {
            pieces: all,
            line_trig,
            count: pieces.len() as u8,
            closed: false,
        })
    }

    /// A full counter-clockwise circle (a closed path: arc length wraps at `2π·radius`).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] unless `radius` is finite and positive.
    pub fn circle(centre: [f32; 2], radius: f32, start: f32) -> Result<Path> {
        let mut p = Path::new(&[Piece::arc(centre, radius, start, TAU)])?;
        p.closed = true;
        Ok(p)
    }

    /// The pieces.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces[..(self.count as usize).min(MAX_PIECES)]
    }

    /// Whether arc length wraps around (a ring).
    pub const fn is_closed(&self) -> bool {
        self.closed
    }

    /// Total length (m).
    pub fn length(&self) -> f32 {
        self.pieces().iter().map(Piece::length).sum()
    }

    /// Closest point of the path to `p` (ties go to the earlier piece). Bounded: one pass
    /// over at most [`MAX_PIECES`] pieces.
    pub fn project(&self, p: [f32; 2]) -> Projection {
        let mut best = Projection {
            distance: f32::INFINITY,
            lateral: 0.0,
            s: 0.0,
            heading: 0.0,
            closest: p,
            heading_grad: [0.0, 0.0],
        };
        // First pass: squared distances only; then the full projection on the nearest piece.
        // A single piece is the nearest whatever its distance (the pass could only pick 0).
        let pieces = self.pieces();
        let mut best_i = 0;
        if pieces.len() > 1 {
            let mut best_d2 = f32::INFINITY;
            for (i, piece) in pieces.iter().enumerate() {
                let d2 = piece.nearest(p).0;
                if d2 < best_d2 {
                    best_d2 = d2;
                    best_i = i;
                }
            }
        }
        let offset = offset_before(pieces, best_i);
        if let Some(piece) = pieces.get(best_i) {
            let (d, s, c, h, g) = piece.project(p);
            best = Projection {
                distance: d,
                lateral: 0.0,
                s: offset + s,
                heading: h,
                closest: c,
                heading_grad: g,
            };
        }
        let (dx, dy) = (p[0] - best.closest[0], p[1] - best.closest[1]);
        // Lines: the heading is the piece's constant one, whose cosine and sine are cached.
        let (c, s) = match (pieces.get(best_i), self.line_trig.get(best_i)) {
            (Some(Piece::Line { .. }), Some(&[c, s])) => (c, s),
            _ => (cosf(best.heading), sinf(best.heading)),
        };
        best.lateral = c * dy - s * dx;
        best
    }

    /// As [`Path::nearest`], plus, for a path of one line piece whose squared distance is
    /// below infinity, the clamped local arc length `t` and the cached `(cos, sin)` of its
    /// heading (exactly what [`Piece::project`] would compute for `t`).
    #[inline]
    fn nearest_line(&self, p: [f32; 2]) -> (f32, [f32; 2], Option<LineHit>) {
        if let ([Piece::Line { a, dir, len, .. }], Some(&trig)) =
            (self.pieces(), self.line_trig.first())
        {
            // The body of `Piece::nearest` for a line, keeping `t`.
            let t = super::clamp_to((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1], 0.0, *len);
            let c = [a[0] + t * dir[0], a[1] + t * dir[1]];
            let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
            let d2 = dx * dx + dy * dy;
            return if d2 < f32::INFINITY {
                (sqrtf(d2), c, Some((t, trig)))
            } else {
                (sqrtf(f32::INFINITY), p, None)
            };
        }
        let (d, c) = self.nearest(p);
        (d, c, None)
    }

    /// Distance (m) from `p` to the path and the closest point, without direction or arc
    /// length (cheaper than [`Path::project`]). Bounded: one pass over the pieces.
    pub fn nearest(&self, p: [f32; 2]) -> (f32, [f32; 2]) {
        let mut best = (f32::INFINITY, p);
        for piece in self.pieces() {
            let n = piece.nearest(p);
            if n.0 < best.0 {
                best = n;
            }
        }
        (sqrtf(best.0), best.1)
    }

    /// Point (m) and travel direction (rad) at arc length `s`. Closed paths wrap `s`; open
    /// paths extend straight along the first/last tangent beyond their ends.
    pub fn point_at(&self, s: f32) -> ([f32; 2], f32) {
        let total = self.length();
        let pieces = self.pieces();
        let mut s = s;
        if self.closed && total > 0.0 {
            s -= total * floorf(s / total);
        }
        if s < 0.0 {
            if let Some(first) = pieces.first() {
                let (p0, h0) = first.point_at(0.0);
                return ([p0[0] + s * cosf(h0), p0[1] + s * sinf(h0)], h0);
            }
        }
        let mut offset = 0.0f32;
        for (i, piece) in pieces.iter().enumerate() {
            let len = piece.length();
            if s <= offset + len || i + 1 == pieces.len() {
                let local = s - offset;
                if local > len {
                    let (pe, he) = piece.point_at(len);
                    let extra = local - len;
                    return ([pe[0] + extra * cosf(he), pe[1] + extra * sinf(he)], he);
                }
                return piece.point_at(local);
            }
            offset += len;
        }
        (self.pieces[0].point_at(0.0).0, 0.0)
    }
}

/// Dimensions of the road of a scenario (m). Part of
/// [`ScenarioConfig`](super::scenario::ScenarioConfig).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Lane width w (m). Default 4 m (highway-env).
    pub lane_width: f32,
    /// Start of the straight roads (x, m). Default −50 m.
    pub road_start: f32,
    /// End of the straight roads (x, m). Default 500 m.
    pub road_end: f32,
    /// Merge: x where the merging lane starts to taper (m). Default 60 m.
    pub merge_start: f32,
    /// Merge: x where the merging lane has joined the main lane (m). Default 120 m.
    pub merge_end: f32,
    /// Intersection: length of each arm beyond the central box (m). Default 100 m.
    pub arm_length: f32,
    /// Roundabout: radius of the outer ring lane's centre R (m). Default 20 m.
    pub ring_radius: f32,
}

impl Default for Geometry {
    fn default() -> Self {
        Geometry::DEFAULT
    }
}

impl Geometry {
    /// The documented defaults.
    pub const DEFAULT: Geometry = Geometry {
        lane_width: 4.0,
        road_start: -50.0,
        road_end: 500.0,
        merge_start: 60.0,
        merge_end: 120.0,
        arm_length: 100.0,
        ring_radius: 20.0,
    };

    /// [`Error::InvalidArgument`] unless all values are finite, `lane_width` ∈ [2, 10],
    /// `road_start + 10 < road_end`, `road_start < merge_start < merge_end < road_end`,
    /// `arm_length > 0` and `ring_radius ≥ 2·lane_width`.
    pub fn validate(&self) -> Result<()> {
        let v = [
            self.lane_width,
            self.road_start,
            self.road_end,
            self.merge_start,
            self.merge_end,
            self.arm_length,
            self.ring_radius,
        ];
        let ok = v.iter().all(|x| x.is_finite())
            && (2.0..=10.0).contains(&self.lane_width)
            && self.road_start + 10.0 < self.road_end
            && self.road_start < self.merge_start
            && self.merge_start < self.merge_end
            && self.merge_end < self.road_end
            && self.arm_length > 0.0
            && self.ring_radius >= 2.0 * self.lane_width;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }

    /// Centre of lane `i` of the straight multi-lane roads: y = i·w (m).
    pub fn lane_y(&self, i: usize) -> f32 {
        i as f32 * self.lane_width
    }

    /// Roundabout: x where the entry road's upper kerb (y = −R + w/2) meets the outer border
    /// circle (radius R + w/2), negative (m).
    pub fn roundabout_kerb_x(&self) -> f32 {
        let ro = self.ring_radius + 0.5 * self.lane_width;
        let yk = self.ring_radius - 0.5 * self.lane_width;
        -sqrtf((ro * ro - yk * yk).max(0.0))
    }
}

/// What a road says about one point ([`Road::query`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadQuery {
    /// Distance to each border (m); entries beyond [`Road::border_count`] are `f32::MAX`.
    pub border: [f32; MAX_BORDERS],
    /// Closest point of each border (m); entries beyond the count are the query point.
    pub border_closest: [[f32; 2]; MAX_BORDERS],
    /// Index of the nearest border.
    pub nearest_border: usize,
    /// Nearest lane centre.
    pub lane: Projection,
    /// Index of the nearest lane.
    pub lane_index: usize,
    /// Whether the point is within half a lane width of some lane centre.
    pub on_road: bool,
}

impl RoadQuery {
    /// Road direction at the point (rad): the travel direction of the nearest lane.
    pub fn direction(&self) -> f32 {
        self.lane.heading
    }
}

/// The lanes and borders of one scenario's road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Road {
    borders: [Path; MAX_BORDERS],
    n_borders: u8,
    lanes: [Path; MAX_LANES],
    n_lanes: u8,
    lane_width: f32,
}

/// Collects up to `N` paths into a fixed array (all error checks are done by the caller's
/// `?` on each `Path::new`).
fn fill<const N: usize>(paths: &[Path]) -> Result<([Path; N], u8)> {
    let first = *paths.first().ok_or(Error::InvalidArgument)?;
    if paths.len() > N {
        return Err(Error::CapacityExceeded);
    }
    let mut out = [first; N];
    out[..paths.len()].copy_from_slice(paths);
    Ok((out, paths.len() as u8))
}

impl Road {
    /// A road from explicit border and lane paths.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] for more than [`MAX_BORDERS`] borders or [`MAX_LANES`]
    /// lanes, [`Error::InvalidArgument`] for no border, no lane, or a lane width that is not
    /// finite and positive.
    pub fn new(borders: &[Path], lanes: &[Path], lane_width: f32) -> Result<Road> {
        if !(lane_width.is_finite() && lane_width > 0.0) {
            return Err(Error::InvalidArgument);
        }
        let (borders, n_borders) = fill::<MAX_BORDERS>(borders)?;
        let (lanes, n_lanes) = fill::<MAX_LANES>(lanes)?;
        Ok(Road {
            borders,
            n_borders,
            lanes,
            n_lanes,
            lane_width,
        })
    }

    /// The road of `scenario` with dimensions `g` (module documentation).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `g` fails [`Geometry::validate`].
    pub fn build(scenario: Scenario, g: &Geometry) -> Result<Road> {
        g.validate()?;
        let w = g.lane_width;
        let h = 0.5 * w;
        let (x0, x1) = (g.road_start, g.road_end);
        let line = |a: [f32; 2], b: [f32; 2]| Path::new(&[Piece::line(a, b)]);
        match scenario {
            Scenario::Overtaking | Scenario::FourLanes => {
                let n = if scenario == Scenario::Overtaking {
                    2
                } else {
                    4
                };
                let top = g.lane_y(n - 1) + h;
                let borders = [line([x0, -h], [x1, -h])?, line([x1, top], [x0, top])?];
                let mut lanes = [borders[0]; 4];
                for (i, l) in lanes.iter_mut().enumerate().take(n) {
                    *l = line([x0, g.lane_y(i)], [x1, g.lane_y(i)])?;
                }
                Road::new(&borders, &lanes[..n], w)
            }
            Scenario::Merge => {
                let (ms, me) = (g.merge_start, g.merge_end);
                let borders = [
                    line([x1, h], [x0, h])?,
                    Path::new(&[
                        Piece::line([x0, -w - h], [ms, -w - h]),
                        Piece::line([ms, -w - h], [me, -h]),
                        Piece::line([me, -h], [x1, -h]),
                    ])?,
                ];
                let lanes = [
                    line([x0, 0.0], [x1, 0.0])?,
                    Path::new(&[
                        Piece::line([x0, -w], [ms, -w]),
                        Piece::line([ms, -w], [me, 0.0]),
                    ])?,
                ];
                Road::new(&borders, &lanes, w)
            }
            Scenario::Intersection => {
                let e = w + g.arm_length;
                let corner = |sx: f32, sy: f32| {
                    Path::new(&[
                        Piece::line([sx * e, sy * w], [sx * w, sy * w]),
                        Piece::line([sx * w, sy * w], [sx * w, sy * e]),
                    ])
                };
                let borders = [
                    corner(-1.0, -1.0)?,
                    corner(1.0, -1.0)?,
                    corner(1.0, 1.0)?,
                    corner(-1.0, 1.0)?,
                ];
                let lanes = [
                    line([-e, -h], [e, -h])?,
                    line([e, h], [-e, h])?,
                    line([h, -e], [h, -w])?,
                    line([h, w], [h, e])?,
                    line([-h, e], [-h, w])?,
                    line([-h, -w], [-h, -e])?,
                ];
                Road::new(&borders, &lanes, w)
            }
            Scenario::Roundabout => {
                let r = g.ring_radius;
                let ro = r + h;
                let xk = g.roundabout_kerb_x();
                let far = -g.arm_length;
                let ak = atan2f(-(r - h), xk); // lower kerb meeting point, in (−π, −π/2)
                let borders = [
                    Path::circle([0.0, 0.0], r - w - h, 0.0)?,
                    Path::new(&[
                        Piece::line([far, -ro], [0.0, -ro]),
                        Piece::arc([0.0, 0.0], ro, -FRAC_PI_2, PI),
                        Piece::line([0.0, ro], [far, ro]),
                    ])?,
                    Path::new(&[
                        Piece::line([far, r - h], [xk, r - h]),
                        Piece::arc([0.0, 0.0], ro, -ak, 2.0 * ak + TAU),
                        Piece::line([xk, -(r - h)], [far, -(r - h)]),
                    ])?,
                ];
                let lanes = [
                    line([far, -r], [0.0, -r])?,
                    Path::circle([0.0, 0.0], r, -FRAC_PI_2)?,
                    Path::circle([0.0, 0.0], r - w, -FRAC_PI_2)?,
                    line([0.0, r], [far, r])?,
                ];
                Road::new(&borders, &lanes, w)
            }
        }
    }

    /// Number of borders.
    pub fn border_count(&self) -> usize {
        (self.n_borders as usize).min(MAX_BORDERS)
    }

    /// The border paths.
    pub fn borders(&self) -> &[Path] {
        &self.borders[..self.border_count()]
    }

    /// The lane-centre paths.
    pub fn lanes(&self) -> &[Path] {
        &self.lanes[..(self.n_lanes as usize).min(MAX_LANES)]
    }

    /// Lane width (m).
    pub const fn lane_width(&self) -> f32 {
        self.lane_width
    }

    /// Distances to every border, nearest lane centre, road direction and on-road flag at
    /// `p` (m). Bounded: one projection per path (≤ [`MAX_BORDERS`] + [`MAX_LANES`] paths).
    pub fn query(&self, p: [f32; 2]) -> RoadQuery {
        let mut border = [f32::MAX; MAX_BORDERS];
        let mut border_closest = [p; MAX_BORDERS];
        let mut nearest_border = 0;
        for (i, b) in self.borders().iter().enumerate() {
            let (d, c) = b.nearest(p);
            border[i] = d;
            border_closest[i] = c;
            if d < border[nearest_border] {
                nearest_border = i;
            }
        }
        let mut lane_index = 0;
        let mut lane_d = f32::INFINITY;
        // The nearest lane's projection if that lane is a single line: `Path::project` would
        // repeat the same clamp and distance on the same values (same bits).
        let mut line_hit = None;
        for (i, l) in self.lanes().iter().enumerate() {
            let (d, c, hit) = l.nearest_line(p);
            if d < lane_d {
                lane_d = d;
                lane_index = i;
                line_hit = hit.map(|(t, trig)| (d, t, c, trig));
            }
        }
        let path = &self.lanes[lane_index.min(MAX_LANES - 1)];
        let lane = match (line_hit, path.pieces.first()) {
            (Some((d, t, c, [cos_h, sin_h])), Some(&Piece::Line { heading, .. })) => {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                Projection {
                    distance: d,
                    lateral: cos_h * dy - sin_h * dx,
                    s: offset_before(path.pieces(), 0) + t,
                    heading,
                    closest: c,
                    heading_grad: [0.0, 0.0],
                }
            }
            _ => path.project(p),
        };
        RoadQuery {
            border,
            border_closest,
            nearest_border,
            lane,
            lane_index,
            on_road: lane.distance <= 0.5 * self.lane_width,
        }
    }
}

/// The formulation of the road queries before the fast paths (kept verbatim, as free
/// functions over the public API) for the bit-identity tests here and in `features`.
#[cfg(test)]
pub(crate) mod reference {
    use super::*;

    /// Old `Piece::nearest`.
    pub(crate) fn piece_nearest(piece: &Piece, p: [f32; 2]) -> (f32, [f32; 2]) {
        match *piece {
            Piece::Line { a, dir, len, .. } => {
                let t = super::super::clamp_to(
                    (p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1],
                    0.0,
                    len,
                );
                let c = [a[0] + t * dir[0], a[1] + t * dir[1]];
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                (dx * dx + dy * dy, c)
            }
            Piece::Arc {
                centre,
                radius,
                sweep,
                ..
            } if sweep.abs() >= TAU => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let rho = sqrtf(dx * dx + dy * dy);
                let c = if rho > 0.0 {
                    [centre[0] + radius * dx / rho, centre[1] + radius * dy / rho]
                } else {
                    [centre[0] + radius, centre[1]]
                };
                let d = rho - radius;
                (d * d, c)
            }
            Piece::Arc {
                centre,
                radius,
                sweep,
                ends,
                ..
            } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let rho = sqrtf(dx * dx + dy * dy);
                let sign = if sweep >= 0.0 { 1.0 } else { -1.0 };
                let [u0, u1] = ends;
                let c0 = sign * (u0[0] * dy - u0[1] * dx);
                let c1 = sign * (dx * u1[1] - dy * u1[0]);
                let inside = if sweep.abs() <= PI {
                    c0 >= 0.0 && c1 >= 0.0
                } else {
                    c0 >= 0.0 || c1 >= 0.0
                };
                if inside && rho > 0.0 {
                    let d = rho - radius;
                    (
                        d * d,
                        [centre[0] + radius * dx / rho, centre[1] + radius * dy / rho],
                    )
                } else {
                    let e0 = [centre[0] + radius * u0[0], centre[1] + radius * u0[1]];
                    let e1 = [centre[0] + radius * u1[0], centre[1] + radius * u1[1]];
                    let d0 = (p[0] - e0[0]) * (p[0] - e0[0]) + (p[1] - e0[1]) * (p[1] - e0[1]);
                    let d1 = (p[0] - e1[0]) * (p[0] - e1[0]) + (p[1] - e1[1]) * (p[1] - e1[1]);
                    if d0 <= d1 {
                        (d0, e0)
                    } else {
                        (d1, e1)
                    }
                }
            }
        }
    }

    /// Old `Piece::project`.
    pub(crate) fn piece_project(piece: &Piece, p: [f32; 2]) -> (f32, f32, [f32; 2], f32, [f32; 2]) {
        match *piece {
            Piece::Line {
                a,
                dir,
                len,
                heading,
            } => {
                let t = super::super::clamp_to(
                    (p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1],
                    0.0,
                    len,
                );
                let c = [a[0] + t * dir[0], a[1] + t * dir[1]];
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                (sqrtf(dx * dx + dy * dy), t, c, heading, [0.0, 0.0])
            }
            Piece::Arc {
                centre,
                radius,
                start,
                sweep,
                ..
            } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let rho2 = dx * dx + dy * dy;
                let rho = sqrtf(rho2);
                let phi = atan2f(dy, dx);
                let sign = if sweep >= 0.0 { 1.0 } else { -1.0 };
                let span = sweep.abs();
                let rel = {
                    let r = sign * (phi - start);
                    r - TAU * floorf(r / TAU)
                };
                if rel <= span || span >= TAU {
                    let (c, s) = (cosf(phi), sinf(phi));
                    let closest = [centre[0] + radius * c, centre[1] + radius * s];
                    let grad = if rho2 > 0.0 {
                        [-dy / rho2, dx / rho2]
                    } else {
                        [0.0, 0.0]
                    };
                    (
                        (rho - radius).abs(),
                        radius * rel,
                        closest,
                        phi + sign * FRAC_PI_2,
                        grad,
                    )
                } else {
                    let (p0, h0) = piece.point_at(0.0);
                    let (p1, h1) = piece.point_at(radius * span);
                    let d0 = (p[0] - p0[0]) * (p[0] - p0[0]) + (p[1] - p0[1]) * (p[1] - p0[1]);
                    let d1 = (p[0] - p1[0]) * (p[0] - p1[0]) + (p[1] - p1[1]) * (p[1] - p1[1]);
                    if d0 <= d1 {
                        (sqrtf(d0), 0.0, p0, h0, [0.0, 0.0])
                    } else {
                        (sqrtf(d1), radius * span, p1, h1, [0.0, 0.0])
                    }
                }
            }
        }
    }

    /// Old `Path::project`.
    pub(crate) fn path_project(path: &Path, p: [f32; 2]) -> Projection {
        let mut best = Projection {
            distance: f32::INFINITY,
            lateral: 0.0,
            s: 0.0,
            heading: 0.0,
            closest: p,
            heading_grad: [0.0, 0.0],
        };
        let pieces = path.pieces();
        let mut best_i = 0;
        let mut best_d2 = f32::INFINITY;
        for (i, piece) in pieces.iter().enumerate() {
            let d2 = piece_nearest(piece, p).0;
            if d2 < best_d2 {
                best_d2 = d2;
                best_i = i;
            }
        }
        let offset = offset_before(pieces, best_i);
        if let Some(piece) = pieces.get(best_i) {
            let (d, s, c, h, g) = piece_project(piece, p);
            best = Projection {
                distance: d,
                lateral: 0.0,
                s: offset + s,
                heading: h,
                closest: c,
                heading_grad: g,
            };
        }
        let (dx, dy) = (p[0] - best.closest[0], p[1] - best.closest[1]);
        best.lateral = cosf(best.heading) * dy - sinf(best.heading) * dx;
        best
    }

    /// Old `Path::nearest`.
    pub(crate) fn path_nearest(path: &Path, p: [f32; 2]) -> (f32, [f32; 2]) {
        let mut best = (f32::INFINITY, p);
        for piece in path.pieces() {
            let n = piece_nearest(piece, p);
            if n.0 < best.0 {
                best = n;
            }
        }
        (sqrtf(best.0), best.1)
    }

    /// Old `Road::query`.
    pub(crate) fn road_query(road: &Road, p: [f32; 2]) -> RoadQuery {
        let mut border = [f32::MAX; MAX_BORDERS];
        let mut border_closest = [p; MAX_BORDERS];
        let mut nearest_border = 0;
        for (i, b) in road.borders().iter().enumerate() {
            let (d, c) = path_nearest(b, p);
            border[i] = d;
            border_closest[i] = c;
            if d < border[nearest_border] {
                nearest_border = i;
            }
        }
        let mut lane_index = 0;
        let mut lane_d = f32::INFINITY;
        for (i, l) in road.lanes().iter().enumerate() {
            let (d, _) = path_nearest(l, p);
            if d < lane_d {
                lane_d = d;
                lane_index = i;
            }
        }
        let lane = path_project(&road.lanes[lane_index.min(MAX_LANES - 1)], p);
        RoadQuery {
            border,
            border_closest,
            nearest_border,
            lane,
            lane_index,
            on_road: lane.distance <= 0.5 * road.lane_width,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn road(s: Scenario) -> Road {
        Road::build(s, &Geometry::DEFAULT).unwrap()
    }

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn wrap_angle_range() {
        for k in -50..50 {
            let a = k as f32 * 0.37;
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-6 && w <= PI + 1e-6);
            assert!(close((w - a).sin(), 0.0, 1e-4) && (w - a).cos() > 0.999);
        }
        assert!(close(wrap_angle(PI), PI, 1e-6));
        assert!(close(wrap_angle(-PI), PI, 1e-6));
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

    #[test]
    fn path_point_at_and_projection_agree() {
        let g = Geometry::DEFAULT;
        let p = Path::new(&[
            Piece::line([-30.0, -20.0], [0.0, -20.0]),
            Piece::arc([0.0, 0.0], 20.0, -FRAC_PI_2, PI),
            Piece::line([0.0, 20.0], [-50.0, 20.0]),
        ])
        .unwrap();
        assert!(close(p.length(), 30.0 + 20.0 * PI + 50.0, 1e-3));
        for k in 0..60 {
            let s = k as f32 * 2.0;
            let (pt, h) = p.point_at(s);
            let pr = p.project(pt);
            assert!(pr.distance < 1e-3, "s {s}");
            assert!(close(pr.s, s, 2e-3), "s {s} got {}", pr.s);
            assert!(close(wrap_angle(pr.heading - h), 0.0, 1e-4));
            // A point 1 m to the left has lateral +1.
            let left = [pt[0] - h.sin(), pt[1] + h.cos()];
            assert!(close(p.project(left).lateral, 1.0, 1e-3));
        }
        let c = Path::circle([0.0, 0.0], g.ring_radius, 0.0).unwrap();
        let (a, _) = c.point_at(c.length() + 1.0);
        let (b, _) = c.point_at(1.0);
        assert!(close(a[0], b[0], 1e-3) && close(a[1], b[1], 1e-3));
        assert_eq!(Path::new(&[]), Err(Error::InvalidArgument));
        assert_eq!(
            Path::new(&[Piece::line([0.0, 0.0], [0.0, 0.0])]),
            Err(Error::InvalidArgument)
        );
    }

    #[test]
    fn nearest_agrees_with_project_on_partial_arcs() {
        let mut r = crate::rng::Rng::from_seed(5);
        for &(start, sweep) in &[
            (0.3f32, 1.2f32),
            (-1.0, 4.0),
            (2.0, -2.5),
            (1.0, -5.5),
            (-FRAC_PI_2, PI),
        ] {
            let arc = Piece::arc([1.0, -2.0], 7.0, start, sweep);
            for _ in 0..2000 {
                let p = [r.uniform_in(-15.0, 17.0), r.uniform_in(-18.0, 14.0)];
                let (d2, c) = arc.nearest(p);
                let (d, _, cp, _, _) = arc.project(p);
                assert!(
                    (d2.sqrt() - d).abs() < 1e-3,
                    "{start} {sweep} {p:?}: {} vs {d}",
                    d2.sqrt()
                );
                if (d2.sqrt() - d).abs() < 1e-4 {
                    // Same distance; the closest points agree unless two are equidistant.
                    let gap = ((c[0] - cp[0]).powi(2) + (c[1] - cp[1]).powi(2)).sqrt();
                    assert!(gap < 1e-2 || d > 6.9, "{p:?} {c:?} {cp:?}");
                }
            }
        }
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
                roads.push(Road::build(s, &g).unwrap());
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
                let (q, want) = (r.query(p), reference::road_query(r, p));
                assert_eq!(query_bits(&q), query_bits(&want), "{p:?}");
                assert_eq!(
                    (q.nearest_border, q.lane_index, q.on_road),
                    (want.nearest_border, want.lane_index, want.on_road)
                );
                for path in r.borders().iter().chain(r.lanes()) {
                    let (a, b) = (path.project(p), reference::path_project(path, p));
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
                    let (a, b) = (path.nearest(p), reference::path_nearest(path, p));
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
        assert_eq!(
            Road::build(Scenario::Merge, &g),
            Err(Error::InvalidArgument)
        );
        let mut g = Geometry::DEFAULT;
        g.merge_end = g.merge_start;
        assert_eq!(g.validate(), Err(Error::InvalidArgument));
    }
}
