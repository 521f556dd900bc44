//! A road described by its caller (thesis section 3.1, figures 3.1–3.6; DESIGN.md section 2,
//! "the spine"): a fixed set of **lane-centre paths** (each with a direction of travel) and
//! **border paths**, each a [`Path`] of line segments and circular arcs, and one lane width.
//! For any point the road answers ([`Road::query`]): the distance to each border, the
//! nearest lane centre (distance, signed lateral offset, arc length) and the road direction
//! there (the travel direction of the nearest lane, in rad), and whether the point is on the
//! road (within half a lane width of some lane centre). All distances are in metres.
//!
//! A road is built once — from paths ([`Road::new`]), from a flat description a C caller
//! fills ([`description`]), or as one of the five thesis scenarios' presets
//! ([`crate::scenario`]) — and then borrowed by the simulator, the features and the
//! segmentation. It is a plain `Copy` value of fixed size (no allocation).

pub mod path;

pub use path::{wrap_angle, Path, Piece, Projection, MAX_PIECES};

use crate::{Error, Result};
use path::offset_before;

/// Largest number of border paths of a road.
pub const MAX_BORDERS: usize = 4;
/// Largest number of lane-centre paths of a road.
pub const MAX_LANES: usize = 6;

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

/// The lanes and borders of a road (module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Road {
    borders: [Path; MAX_BORDERS],
    n_borders: u8,
    lanes: [Path; MAX_LANES],
    n_lanes: u8,
    /// Always zero: the two bytes that would otherwise be padding (reproducible bytes).
    pad: [u8; 2],
    lane_width: f32,
}

// No padding byte (issue 14, item 4): the size is the sum of the fields' sizes.
const _: () = assert!(
    size_of::<Road>()
        == size_of::<[Path; MAX_BORDERS]>()
            + size_of::<[Path; MAX_LANES]>()
            + 2 * size_of::<u8>()
            + 2
            + size_of::<f32>()
);

impl Road {
    /// A road of no paths: the blank a road is built over in place ([`Road::build_with`]),
    /// e.g. inside an object in caller memory, so that no copy of the ~1.5 KB road passes
    /// through the stack. Not a usable road (no lane, no border, lane width 0).
    pub const BLANK: Road = Road {
        borders: [Path::BLANK; MAX_BORDERS],
        n_borders: 0,
        lanes: [Path::BLANK; MAX_LANES],
        n_lanes: 0,
        pad: [0; 2],
        lane_width: 0.0,
    };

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
        for (paths, cap) in [(borders, MAX_BORDERS), (lanes, MAX_LANES)] {
            if paths.is_empty() {
                return Err(Error::InvalidArgument);
            }
            if paths.len() > cap {
                return Err(Error::CapacityExceeded);
            }
        }
        let mut road = Road::BLANK;
        let at = |p: &[Path], i: usize| p.get(i).copied().ok_or(Error::InvalidArgument);
        road.build_with(
            lane_width,
            borders.len(),
            lanes.len(),
            |i| at(borders, i),
            |i| at(lanes, i),
        )?;
        Ok(road)
    }

    /// Builds the road in place, path by path: lane `i` (`i < n_lanes`) is `lane(i)`, border
    /// `i` is `border(i)`, so no array of paths and no second road is ever on the stack.
    /// Validates first ([`Road::check_with`]: every path is made once and dropped), then
    /// writes: on error the road is unchanged.
    ///
    /// # Errors
    /// As [`Road::check_with`].
    pub fn build_with<E: From<Error>>(
        &mut self,
        lane_width: f32,
        n_borders: usize,
        n_lanes: usize,
        mut border: impl FnMut(usize) -> core::result::Result<Path, E>,
        mut lane: impl FnMut(usize) -> core::result::Result<Path, E>,
    ) -> core::result::Result<(), E> {
        Road::check_with(lane_width, n_borders, n_lanes, &mut border, &mut lane)?;
        for (i, dst) in self.lanes.iter_mut().take(n_lanes).enumerate() {
            *dst = lane(i)?;
        }
        for (i, dst) in self.borders.iter_mut().take(n_borders).enumerate() {
            *dst = border(i)?;
        }
        // ≤ MAX_LANES, MAX_BORDERS (checked): the casts are exact.
        self.n_lanes = n_lanes as u8;
        self.n_borders = n_borders as u8;
        self.lane_width = lane_width;
        Ok(())
    }

    /// Checks what [`Road::build_with`] would build, without building it: asks every lane,
    /// then every border (each path is made and dropped, one at a time).
    ///
    /// # Errors
    /// In this order: [`Error::CapacityExceeded`] for more than [`MAX_LANES`] lanes, the
    /// first error of `lane`, [`Error::CapacityExceeded`] for more than [`MAX_BORDERS`]
    /// borders, the first error of `border`, then [`Error::InvalidArgument`] for a lane width
    /// that is not finite and positive, no border or no lane.
    pub fn check_with<E: From<Error>>(
        lane_width: f32,
        n_borders: usize,
        n_lanes: usize,
        mut border: impl FnMut(usize) -> core::result::Result<Path, E>,
        mut lane: impl FnMut(usize) -> core::result::Result<Path, E>,
    ) -> core::result::Result<(), E> {
        if n_lanes > MAX_LANES {
            return Err(Error::CapacityExceeded.into());
        }
        for i in 0..n_lanes {
            lane(i)?;
        }
        if n_borders > MAX_BORDERS {
            return Err(Error::CapacityExceeded.into());
        }
        for i in 0..n_borders {
            border(i)?;
        }
        if !(lane_width.is_finite() && lane_width > 0.0) || n_borders == 0 || n_lanes == 0 {
            return Err(Error::InvalidArgument.into());
        }
        Ok(())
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
            // A one-line border takes the shortcut of `nearest_line` (the same distance and point).
            let (d, c, _) = b.nearest_line(p);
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
        let lane = match (line_hit, path.pieces().first()) {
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
    use core::f32::consts::{FRAC_PI_2, PI, TAU};
    use libm::{atan2f, cosf, floorf, sinf, sqrtf};

    /// Old `Piece::nearest`.
    pub(crate) fn piece_nearest(piece: &Piece, p: [f32; 2]) -> (f32, [f32; 2]) {
        match *piece {
            Piece::Line { a, dir, len, .. } => {
                let t = crate::math::clamp_to(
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
                ..
            } => {
                let t = crate::math::clamp_to(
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
