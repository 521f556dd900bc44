//! Collision between two cars: overlap of their oriented rectangles by the separating-axis
//! theorem (thesis section 3.1; highway-env's `are_polygons_intersecting` without the swept
//! test). Two convex rectangles are disjoint iff their projections on one of the four edge
//! normals are disjoint.

use super::vehicle::State;
use crate::math::trig::sincos;

/// An oriented rectangle: centre (m), heading (rad), half length and half width (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientedBox {
    /// Centre (m).
    pub centre: [f32; 2],
    /// Unit vector along the length.
    pub axis: [f32; 2],
    /// Half length (m).
    pub half_length: f32,
    /// Half width (m).
    pub half_width: f32,
}

impl OrientedBox {
    /// The footprint of a car of `length` × `width` (m) in state `s`.
    pub fn of_car(s: &State, length: f32, width: f32) -> OrientedBox {
        OrientedBox {
            centre: [s.x, s.y],
            axis: {
                let (s, c) = sincos(s.heading);
                [c, s]
            },
            half_length: 0.5 * length,
            half_width: 0.5 * width,
        }
    }

    /// Half extent of the box's projection on the unit vector `k`.
    #[inline]
    fn radius_on(&self, k: [f32; 2]) -> f32 {
        let along = self.axis[0] * k[0] + self.axis[1] * k[1];
        let across = -self.axis[1] * k[0] + self.axis[0] * k[1];
        self.half_length * along.abs() + self.half_width * across.abs()
    }

    /// The four corners, counter-clockwise from front-left (m).
    pub fn corners(&self) -> [[f32; 2]; 4] {
        let [c, s] = self.axis;
        let (l, w) = (self.half_length, self.half_width);
        let at = |a: f32, b: f32| {
            [
                self.centre[0] + a * c - b * s,
                self.centre[1] + a * s + b * c,
            ]
        };
        [at(l, w), at(-l, w), at(-l, -w), at(l, -w)]
    }
}

/// Whether the interiors of two oriented rectangles intersect (touching edges do not count).
/// Bounded: a bounding-circle rejection, then four projections.
pub fn overlap(a: &OrientedBox, b: &OrientedBox) -> bool {
    let d = [b.centre[0] - a.centre[0], b.centre[1] - a.centre[1]];
    let ra = a.half_length + a.half_width;
    let rb = b.half_length + b.half_width;
    if d[0] * d[0] + d[1] * d[1] >= (ra + rb) * (ra + rb) {
        return false;
    }
    let axes = [
        a.axis,
        [-a.axis[1], a.axis[0]],
        b.axis,
        [-b.axis[1], b.axis[0]],
    ];
    axes.iter().all(|k| {
        let dist = (d[0] * k[0] + d[1] * k[1]).abs();
        dist < a.radius_on(*k) + b.radius_on(*k)
    })
}

/// Whether two cars of the same `length` × `width` (m) collide.
pub fn cars_collide(a: &State, b: &State, length: f32, width: f32) -> bool {
    // Bounding circles first, before any sine or cosine.
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    if dx * dx + dy * dy >= (length + width) * (length + width) {
        return false;
    }
    overlap(
        &OrientedBox::of_car(a, length, width),
        &OrientedBox::of_car(b, length, width),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent reference: two convex polygons intersect iff a corner of one lies strictly
    /// inside the other or two edges properly cross (brute force on the corners).
    fn brute(a: &OrientedBox, b: &OrientedBox) -> bool {
        fn inside(p: [f32; 2], q: &[[f32; 2]; 4]) -> bool {
            (0..4).all(|i| {
                let (u, v) = (q[i], q[(i + 1) % 4]);
                (v[0] - u[0]) * (p[1] - u[1]) - (v[1] - u[1]) * (p[0] - u[0]) > 1e-4
            })
        }
        fn cross(p: [f32; 2], q: [f32; 2], r: [f32; 2]) -> f32 {
            (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        }
        let (ca, cb) = (a.corners(), b.corners());
        if ca.iter().any(|p| inside(*p, &cb)) || cb.iter().any(|p| inside(*p, &ca)) {
            return true;
        }
        for i in 0..4 {
            for j in 0..4 {
                let (p1, p2) = (ca[i], ca[(i + 1) % 4]);
                let (q1, q2) = (cb[j], cb[(j + 1) % 4]);
                let d1 = cross(p1, p2, q1);
                let d2 = cross(p1, p2, q2);
                let d3 = cross(q1, q2, p1);
                let d4 = cross(q1, q2, p2);
                if d1 * d2 < -1e-4 && d3 * d4 < -1e-4 {
                    return true;
                }
            }
        }
        false
    }

    #[test]
    fn axis_aligned_cases() {
        let a = State::new(0.0, 0.0, 0.0, 0.0);
        assert!(cars_collide(&a, &State::new(4.9, 0.0, 0.0, 0.0), 5.0, 2.0));
        assert!(!cars_collide(&a, &State::new(5.1, 0.0, 0.0, 0.0), 5.0, 2.0));
        assert!(cars_collide(&a, &State::new(0.0, 1.9, 0.0, 0.0), 5.0, 2.0));
        assert!(!cars_collide(&a, &State::new(0.0, 2.1, 0.0, 0.0), 5.0, 2.0));
        // Perpendicular: b's half length 2.5 along y.
        let b = State::new(3.4, 0.0, core::f32::consts::FRAC_PI_2, 0.0);
        assert!(cars_collide(&a, &b, 5.0, 2.0));
        let b = State::new(3.6, 0.0, core::f32::consts::FRAC_PI_2, 0.0);
        assert!(!cars_collide(&a, &b, 5.0, 2.0));
    }

    #[test]
    fn agrees_with_brute_force_on_a_grid() {
        let a = OrientedBox::of_car(&State::new(0.3, -0.2, 0.37, 0.0), 5.0, 2.0);
        let mut hits = 0;
        let mut n = 0;
        for ix in -14..=14 {
            for iy in -10..=10 {
                for ih in 0..12 {
                    let s = State::new(ix as f32 * 0.45, iy as f32 * 0.45, ih as f32 * 0.53, 0.0);
                    let b = OrientedBox::of_car(&s, 5.0, 2.0);
                    let sat = overlap(&a, &b);
                    let bf = brute(&a, &b);
                    assert_eq!(sat, bf, "{s:?}");
                    hits += sat as usize;
                    n += 1;
                }
            }
        }
        assert!(hits > n / 10 && hits < n, "{hits} of {n}");
    }
}
