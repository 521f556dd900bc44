//! Paths of a road (thesis section 3.1): chains of at most [`MAX_PIECES`] line segments and
//! circular arcs with a direction of travel — a lane centre, a border or a route. A path
//! answers the closest point to a query point ([`Path::project`]: distance, signed lateral
//! offset, arc length, travel direction) and the point at an arc length ([`Path::point_at`]).
//! All distances are in metres, angles in radians, x to the east, y to the north.

use crate::math::{clamp_to, copy_prefix};
use crate::{Error, Result};
use core::f32::consts::{FRAC_PI_2, PI, TAU};
use libm::{atan2f, cosf, floorf, sinf, sqrtf};

/// Largest number of pieces of one path.
pub const MAX_PIECES: usize = 3;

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
///
/// Laid out without padding bytes (`repr(u32)`: a 4-byte tag, then the variant's floats, both
/// variants 36 bytes long), so that a road or world in caller memory has reproducible bytes
/// (issue 14, item 4).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(u32)]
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
        /// Always zero: makes a line as long as an arc, so that no padding byte follows it.
        pad: [f32; 3],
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

// No padding byte (issue 14, item 4): a 4-byte tag and 9 floats in either variant.
const _: () = assert!(size_of::<Piece>() == size_of::<u32>() + 9 * size_of::<f32>());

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
            pad: [0.0; 3],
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
                let t = clamp_to((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1], 0.0, len);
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
                ..
            } => {
                let t = clamp_to((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1], 0.0, len);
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
pub(super) type LineHit = (f32, [f32; 2]);

/// Arc length (m) of the pieces before piece `i`, summed in order (as [`Path::project`]).
#[inline]
pub(super) fn offset_before(pieces: &[Piece], i: usize) -> f32 {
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
    /// Always zero: the two bytes that would otherwise be padding (reproducible bytes).
    pad: [u8; 2],
}

// No padding byte (issue 14, item 4): the size is the sum of the fields' sizes.
const _: () = assert!(
    size_of::<Path>()
        == size_of::<[Piece; MAX_PIECES]>()
            + size_of::<[[f32; 2]; MAX_PIECES]>()
            + size_of::<u8>()
            + size_of::<bool>()
            + 2
);

impl Path {
    /// A path of no pieces: the placeholder of unused and not yet built paths of a road
    /// built in place ([`crate::road::Road::BLANK`]). Not a usable path (no piece). All zero
    /// bits, so writing a blank road is a memset, not a copy of a constant kept in flash.
    pub const BLANK: Path = Path {
        pieces: [Piece::Line {
            a: [0.0, 0.0],
            dir: [0.0, 0.0],
            len: 0.0,
            heading: 0.0,
            pad: [0.0; 3],
        }; MAX_PIECES],
        line_trig: [[0.0, 0.0]; MAX_PIECES],
        count: 0,
        closed: false,
        pad: [0; 2],
    };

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
        let first = *pieces.first().ok_or(Error::InvalidArgument)?;
        let mut all = [first; MAX_PIECES];
        copy_prefix(&mut all, pieces);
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
            pad: [0; 2],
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
    pub(super) fn nearest_line(&self, p: [f32; 2]) -> (f32, [f32; 2], Option<LineHit>) {
        if let ([Piece::Line { a, dir, len, .. }], Some(&trig)) =
            (self.pieces(), self.line_trig.first())
        {
            // The body of `Piece::nearest` for a line, keeping `t`.
            let t = clamp_to((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1], 0.0, *len);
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn path_point_at_and_projection_agree() {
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
        let c = Path::circle([0.0, 0.0], 20.0, 0.0).unwrap();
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
}
