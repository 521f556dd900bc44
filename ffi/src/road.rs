//! `consim_road_t`: a road the caller describes (thesis section 3.1; DESIGN.md section 2), in
//! caller memory, and the reward features of section 6.2 on it. Built once by
//! `consim_road_init` from a `consim_road_config_t` — lane centre lines and borders, each a
//! path of up to `CONSIM_ROAD_MAX_PIECES` line segments and circular arcs, one lane width and
//! the speed limit — and then only borrowed: `consim_road_features_*` read the caller's
//! arrays of states on it without rebuilding anything (the five thesis scenarios' roads are
//! such descriptions, see `examples_c/road.c`).
//!
//! Arrays of states are `[x, y, heading, speed]` per step (m, m, rad, m/s), actions
//! `[steering, acceleration]` (rad, m/s²); step `t` holds the action taken at time `t` and
//! the ego/NPC states it led to. Five features per step, in the order of
//! `consim_features_step`.

use crate::check::input;
use crate::features::{per_step, step_arrays, sum};
use crate::handle::{self, assert_layout, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::features::FeatureMap;
use consim_core::road::{Path, Piece, Road, MAX_BORDERS, MAX_LANES, MAX_PIECES};
use core::ffi::c_void;

/// Largest number of pieces of one path.
pub const CONSIM_ROAD_MAX_PIECES: usize = 3;
/// Largest number of lane-centre paths of a road.
pub const CONSIM_ROAD_MAX_LANES: usize = 6;
/// Largest number of border paths of a road.
pub const CONSIM_ROAD_MAX_BORDERS: usize = 4;
/// Bytes of memory a `consim_road_t` needs (equals `consim_road_footprint`, tested).
pub const CONSIM_ROAD_FOOTPRINT: usize = 2048;
/// Piece kind: the segment from `(x0, y0)` to `(x1, y1)` (distinct points).
pub const CONSIM_ROAD_PIECE_LINE: u32 = 0;
/// Piece kind: the arc of `radius` (> 0) around `(x0, y0)` from polar angle `start` (rad)
/// sweeping `sweep` rad (positive = counter-clockwise, 0 < |sweep| ≤ 2π).
pub const CONSIM_ROAD_PIECE_ARC: u32 = 1;
/// Piece kind: the full counter-clockwise circle of `radius` around `(x0, y0)` starting at
/// polar angle `start`, a closed path (arc length wraps); it must be its path's only piece.
pub const CONSIM_ROAD_PIECE_CIRCLE: u32 = 2;

const _: () = {
    assert!(CONSIM_ROAD_MAX_PIECES == MAX_PIECES);
    assert!(CONSIM_ROAD_MAX_LANES == MAX_LANES);
    assert!(CONSIM_ROAD_MAX_BORDERS == MAX_BORDERS);
};

/// One piece of a path (see `CONSIM_ROAD_PIECE_*`; unused fields are ignored).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_road_piece_t {
    /// `CONSIM_ROAD_PIECE_LINE`, `_ARC` or `_CIRCLE`.
    pub kind: u32,
    /// Line: start x; arc, circle: centre x (m).
    pub x0: f32,
    /// Line: start y; arc, circle: centre y (m).
    pub y0: f32,
    /// Line: end x (m).
    pub x1: f32,
    /// Line: end y (m).
    pub y1: f32,
    /// Arc, circle: radius (m), > 0.
    pub radius: f32,
    /// Arc, circle: polar angle of the start point (rad).
    pub start: f32,
    /// Arc: swept angle (rad), 0 < |sweep| ≤ 2π.
    pub sweep: f32,
}

/// A path: `n_pieces` (1..=`CONSIM_ROAD_MAX_PIECES`) pieces traversed in order, in the
/// direction of travel (a lane's centre line, or a border).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_road_path_t {
    /// Number of pieces used.
    pub n_pieces: u32,
    /// The pieces; entries from `n_pieces` on are ignored.
    pub pieces: [consim_road_piece_t; CONSIM_ROAD_MAX_PIECES],
}

/// A road: lane centre lines, borders, lane width (a point is on the road within half a lane
/// width of a lane centre), and the speed limit of the speed feature.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_road_config_t {
    /// Lane width (m), > 0.
    pub lane_width: f32,
    /// Speed limit v_max (m/s), > 0: the speed feature is `((v − v_max)/v_max)²`.
    pub speed_limit: f32,
    /// Number of lanes, 1..=`CONSIM_ROAD_MAX_LANES`.
    pub n_lanes: u32,
    /// Number of borders, 1..=`CONSIM_ROAD_MAX_BORDERS`.
    pub n_borders: u32,
    /// Lane centre lines (entries from `n_lanes` on are ignored).
    pub lanes: [consim_road_path_t; CONSIM_ROAD_MAX_LANES],
    /// Borders (entries from `n_borders` on are ignored).
    pub borders: [consim_road_path_t; CONSIM_ROAD_MAX_BORDERS],
}

/// Opaque handle of a road; points into memory the caller owns.
pub struct consim_road_t {
    _private: [u8; 0],
}

/// The road object: the road and the feature map on it.
pub(crate) struct RoadObject {
    road: Road,
    map: FeatureMap,
}

impl Object for RoadObject {
    const MAGIC: u32 = 0xC515_0D01;
    const HEADER_BYTES: usize = CONSIM_ROAD_FOOTPRINT;
}
const _: () = assert_layout::<RoadObject>();
impl handle::Blank for RoadObject {
    const BLANK: RoadObject = RoadObject {
        road: Road::BLANK,
        map: FeatureMap::BLANK,
    };
}

/// The core's piece of a C piece (kind and finiteness checked; lengths by `Path::new`).
fn piece(p: &consim_road_piece_t) -> Result<Piece, consim_status_t> {
    let used: &[f32] = match p.kind {
        CONSIM_ROAD_PIECE_LINE => &[p.x0, p.y0, p.x1, p.y1],
        CONSIM_ROAD_PIECE_ARC => &[p.x0, p.y0, p.radius, p.start, p.sweep],
        CONSIM_ROAD_PIECE_CIRCLE => &[p.x0, p.y0, p.radius, p.start],
        _ => return Err(CONSIM_STATUS_UNKNOWN_ENUM),
    };
    if used.iter().any(|v| !v.is_finite()) {
        return Err(CONSIM_STATUS_NON_FINITE);
    }
    Ok(match p.kind {
        CONSIM_ROAD_PIECE_LINE => Piece::line([p.x0, p.y0], [p.x1, p.y1]),
        _ => {
            if p.radius <= 0.0 {
                return Err(CONSIM_STATUS_INVALID_ARGUMENT);
            }
            Piece::arc([p.x0, p.y0], p.radius, p.start, p.sweep)
        }
    })
}

/// The core's path of a C path.
fn path(c: &consim_road_path_t) -> Result<Path, consim_status_t> {
    let n = c.n_pieces as usize;
    if n > MAX_PIECES {
        return Err(CONSIM_STATUS_CAPACITY_EXCEEDED);
    }
    let given = c.pieces.get(..n).ok_or(CONSIM_STATUS_CAPACITY_EXCEEDED)?;
    let mut pieces = [Piece::line([0.0, 0.0], [1.0, 0.0]); MAX_PIECES];
    for (dst, src) in pieces.iter_mut().zip(given) {
        *dst = piece(src)?;
    }
    match given {
        [one] if one.kind == CONSIM_ROAD_PIECE_CIRCLE => {
            Path::circle([one.x0, one.y0], one.radius, one.start).map_err(consim_status_t::from)
        }
        _ if given.iter().any(|p| p.kind == CONSIM_ROAD_PIECE_CIRCLE) => {
            Err(CONSIM_STATUS_INVALID_ARGUMENT)
        }
        _ => Path::new(pieces.get(..n).unwrap_or(&[])).map_err(consim_status_t::from),
    }
}

/// Path `i` of `given` (an index past the array: `CONSIM_STATUS_CAPACITY_EXCEEDED`).
fn path_at(given: &[consim_road_path_t], i: usize) -> Result<Path, consim_status_t> {
    path(given.get(i).ok_or(CONSIM_STATUS_CAPACITY_EXCEEDED)?)
}

/// The feature map of a C road description, after the checks of its numbers.
fn feature_map(c: &consim_road_config_t) -> Result<FeatureMap, consim_status_t> {
    if !c.lane_width.is_finite() || !c.speed_limit.is_finite() {
        return Err(CONSIM_STATUS_NON_FINITE);
    }
    FeatureMap::for_speed_limit(c.speed_limit).map_err(consim_status_t::from)
}

/// Checks a whole C road description (nothing is built: each path is made and dropped).
fn check(c: &consim_road_config_t) -> Result<(), consim_status_t> {
    feature_map(c)?;
    Road::check_with(
        c.lane_width,
        c.n_borders as usize,
        c.n_lanes as usize,
        |i| path_at(&c.borders, i),
        |i| path_at(&c.lanes, i),
    )
}

/// Builds the road object of a checked C road description in place.
fn build(c: &consim_road_config_t, obj: &mut RoadObject) -> Result<(), consim_status_t> {
    obj.map = feature_map(c)?;
    obj.road.build_with(
        c.lane_width,
        c.n_borders as usize,
        c.n_lanes as usize,
        |i| path_at(&c.borders, i),
        |i| path_at(&c.lanes, i),
    )
}

/// Writes the bytes a `consim_road_t` needs to `*out_bytes` (always `CONSIM_ROAD_FOOTPRINT`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED` (`out_bytes`).
///
/// # Safety
/// `out_bytes` must be NULL or valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_road_footprint(out_bytes: *mut usize) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { crate::check::Out::new(out_bytes) });
    out.write(CONSIM_ROAD_FOOTPRINT);
    CONSIM_STATUS_OK
}

/// Builds the road `*config` describes in `mem` and writes its handle to `*out_road`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (`mem`, `config`, `out_road`),
/// `CONSIM_STATUS_MISALIGNED` (`mem` or `config` not aligned), `CONSIM_STATUS_BUFFER_TOO_SMALL`
/// (`mem_len < CONSIM_ROAD_FOOTPRINT`), `CONSIM_STATUS_UNKNOWN_ENUM` (a piece kind),
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in a used piece field, the lane width or the speed
/// limit), `CONSIM_STATUS_CAPACITY_EXCEEDED` (more than `CONSIM_ROAD_MAX_PIECES` pieces in a
/// path, `CONSIM_ROAD_MAX_LANES` lanes or `CONSIM_ROAD_MAX_BORDERS` borders),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (no lane, no border, a path without pieces, a piece of
/// zero length, a radius ≤ 0, a circle that is not its path's only piece, a lane width or
/// speed limit ≤ 0). Nothing is written on error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding another live object; `config`
/// NULL or pointing to one `consim_road_config_t`; `out_road` NULL or valid for one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_road_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_road_config_t,
    out_road: *mut *mut consim_road_t,
) -> consim_status_t {
    // SAFETY: forwarded. Borrowed, not copied: the description is about 1 KB, and this call
    // should stay light on a microcontroller's stack.
    let c = tri!(unsafe { input(config, 1) });
    let Some(c) = c.first() else {
        return CONSIM_STATUS_NULL_POINTER;
    };
    tri!(check(c));
    // Built in place in `mem` (the ~1.5 KB road never passes through the stack).
    // SAFETY: forwarded.
    unsafe { handle::init_in_place(mem, mem_len, |obj| build(c, obj), out_road) }
}

/// De-initialises `road`; later use gives `CONSIM_STATUS_INVALID_HANDLE`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`.
///
/// # Safety
/// `road` NULL or pointing to at least `CONSIM_ROAD_FOOTPRINT` readable, writable bytes.
#[no_mangle]
pub unsafe extern "C" fn consim_road_deinit(road: *mut consim_road_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<RoadObject, _>(road) }
}

/// Features of one step on `road`, written to `out[0..5]` (the formulas of
/// `consim_features_step`, with this road's borders, lanes and speed limit). `ego` and `npc`
/// are `[x, y, heading, speed]` (`ego_len == npc_len == 4`), `action` `[steer, accel]`
/// (`action_len == 2`), `out_len == 5`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (a length other than 4, 2, 4, 5),
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_NON_FINITE`
/// (NaN/inf input). `out` is written only on success; the road is never changed.
///
/// # Safety
/// `road` as `consim_road_deinit`; `ego`, `action`, `npc` their length of readable floats;
/// `out` `out_len` writable floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_road_features_step(
    road: *mut consim_road_t,
    ego: *const f32,
    ego_len: usize,
    action: *const f32,
    action_len: usize,
    npc: *const f32,
    npc_len: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let step =
        tri!(unsafe { step_arrays(ego, ego_len, action, action_len, npc, npc_len, out, out_len) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<RoadObject, _>(road) });
    step.write(&r.road, &r.map)
}

/// Sum of the features over steps `[begin, end)` of a trajectory of `n_steps` steps on
/// `road` given as arrays (as `consim_features_sum`): writes Φ to `out[0..5]` (`out_len == 5`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_EMPTY`
/// (`n_steps == 0` or `begin == end`), `CONSIM_STATUS_BUFFER_TOO_SMALL` (an array shorter
/// than `n_steps` steps), `CONSIM_STATUS_DIMENSION_MISMATCH` (`out_len != 5`),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`begin > end`, `end > n_steps`, or sizes overflow),
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in the range). `out` is written only on success.
///
/// # Safety
/// `road` as `consim_road_deinit`; each array its length of readable floats; `out` `out_len`
/// writable floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_road_features_sum(
    road: *mut consim_road_t,
    ego: *const f32,
    ego_len: usize,
    actions: *const f32,
    actions_len: usize,
    npc: *const f32,
    npc_len: usize,
    n_steps: usize,
    begin: usize,
    end: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<RoadObject, _>(road) });
    // SAFETY: forwarded.
    unsafe {
        sum(
            &r.road,
            &r.map,
            ego,
            ego_len,
            actions,
            actions_len,
            npc,
            npc_len,
            n_steps,
            begin,
            end,
            out,
            out_len,
        )
    }
}

/// Features of every step of a trajectory on `road` given as arrays (as
/// `consim_features_per_step`), written row by row to `out` (`out_len ≥ 5·n_steps`).
///
/// Errors: as `consim_road_features_sum` (without the range errors), plus
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` for `out_len < 5·n_steps`. `out` is written only on
/// success.
///
/// # Safety
/// As `consim_road_features_sum`; `out` `out_len` writable floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_road_features_per_step(
    road: *mut consim_road_t,
    ego: *const f32,
    ego_len: usize,
    actions: *const f32,
    actions_len: usize,
    npc: *const f32,
    npc_len: usize,
    n_steps: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<RoadObject, _>(road) });
    // SAFETY: forwarded.
    unsafe {
        per_step(
            &r.road,
            &r.map,
            ego,
            ego_len,
            actions,
            actions_len,
            npc,
            npc_len,
            n_steps,
            out,
            out_len,
        )
    }
}
