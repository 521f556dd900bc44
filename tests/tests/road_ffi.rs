//! The caller-described road (`consim_road_t`): each of the five preset scenarios' roads,
//! written out by hand from the documented dimensions (lane width 4 m, straight roads from
//! x = −50 to 500 m, merge taper 60–120 m, intersection arms 100 m, ring radius 20 m) through
//! the C description, gives the preset's features bit for bit on expert and perturbed
//! trajectories; a failed init leaves the memory unchanged.

use consim::road::*;
use consim::status::consim_status_t::*;
use consim_core::features::Features;
use consim_core::scenario::Scenario;
use consim_core::sim::{Expert, ExpertStyle, Step, Trajectory, World};
use core::f32::consts::{FRAC_PI_2, PI, TAU};
use std::ptr::null_mut;

#[repr(C, align(8))]
struct Mem([u8; CONSIM_ROAD_FOOTPRINT]);

const NONE: consim_road_piece_t = consim_road_piece_t {
    kind: CONSIM_ROAD_PIECE_LINE,
    x0: 0.0,
    y0: 0.0,
    x1: 0.0,
    y1: 0.0,
    radius: 0.0,
    start: 0.0,
    sweep: 0.0,
};

fn line(x0: f32, y0: f32, x1: f32, y1: f32) -> consim_road_piece_t {
    consim_road_piece_t {
        x0,
        y0,
        x1,
        y1,
        ..NONE
    }
}

fn arc(radius: f32, start: f32, sweep: f32) -> consim_road_piece_t {
    consim_road_piece_t {
        kind: CONSIM_ROAD_PIECE_ARC,
        radius,
        start,
        sweep,
        ..NONE
    }
}

fn path(pieces: &[consim_road_piece_t]) -> consim_road_path_t {
    let mut p = consim_road_path_t {
        n_pieces: pieces.len() as u32,
        pieces: [NONE; CONSIM_ROAD_MAX_PIECES],
    };
    p.pieces[..pieces.len()].copy_from_slice(pieces);
    p
}

fn circle(radius: f32, start: f32) -> consim_road_path_t {
    path(&[consim_road_piece_t {
        kind: CONSIM_ROAD_PIECE_CIRCLE,
        ..arc(radius, start, 0.0)
    }])
}

fn road(
    speed_limit: f32,
    lanes: &[consim_road_path_t],
    borders: &[consim_road_path_t],
) -> consim_road_config_t {
    let mut c = consim_road_config_t {
        lane_width: 4.0,
        speed_limit,
        n_lanes: lanes.len() as u32,
        n_borders: borders.len() as u32,
        lanes: [path(&[NONE]); CONSIM_ROAD_MAX_LANES],
        borders: [path(&[NONE]); CONSIM_ROAD_MAX_BORDERS],
    };
    c.lanes[..lanes.len()].copy_from_slice(lanes);
    c.borders[..borders.len()].copy_from_slice(borders);
    c
}

/// The road of `s`, described by hand (thesis figures 3.1–3.6, module docs of `scenario`).
fn described(s: Scenario) -> consim_road_config_t {
    let l = |x0, y0, x1, y1| path(&[line(x0, y0, x1, y1)]);
    match s {
        Scenario::Overtaking => road(
            15.0,
            &[l(-50.0, 0.0, 500.0, 0.0), l(-50.0, 4.0, 500.0, 4.0)],
            &[l(-50.0, -2.0, 500.0, -2.0), l(500.0, 6.0, -50.0, 6.0)],
        ),
        Scenario::FourLanes => road(
            15.0,
            &[0.0, 4.0, 8.0, 12.0].map(|y| l(-50.0, y, 500.0, y)),
            &[l(-50.0, -2.0, 500.0, -2.0), l(500.0, 14.0, -50.0, 14.0)],
        ),
        Scenario::Merge => road(
            13.0,
            &[
                l(-50.0, 0.0, 500.0, 0.0),
                path(&[line(-50.0, -4.0, 60.0, -4.0), line(60.0, -4.0, 120.0, 0.0)]),
            ],
            &[
                l(500.0, 2.0, -50.0, 2.0),
                path(&[
                    line(-50.0, -6.0, 60.0, -6.0),
                    line(60.0, -6.0, 120.0, -2.0),
                    line(120.0, -2.0, 500.0, -2.0),
                ]),
            ],
        ),
        Scenario::Intersection => {
            let corner = |sx: f32, sy: f32| {
                path(&[
                    line(sx * 104.0, sy * 4.0, sx * 4.0, sy * 4.0),
                    line(sx * 4.0, sy * 4.0, sx * 4.0, sy * 104.0),
                ])
            };
            road(
                10.0,
                &[
                    l(-104.0, -2.0, 104.0, -2.0),
                    l(104.0, 2.0, -104.0, 2.0),
                    l(2.0, -104.0, 2.0, -4.0),
                    l(2.0, 4.0, 2.0, 104.0),
                    l(-2.0, 104.0, -2.0, 4.0),
                    l(-2.0, -4.0, -2.0, -104.0),
                ],
                &[
                    corner(-1.0, -1.0),
                    corner(1.0, -1.0),
                    corner(1.0, 1.0),
                    corner(-1.0, 1.0),
                ],
            )
        }
        Scenario::Roundabout => {
            let (r, ro) = (20.0f32, 22.0f32);
            let xk = -(ro * ro - 18.0f32 * 18.0).sqrt();
            let ak = (-18.0f32).atan2(xk);
            road(
                10.0,
                &[
                    l(-100.0, -r, 0.0, -r),
                    circle(r, -FRAC_PI_2),
                    circle(16.0, -FRAC_PI_2),
                    l(0.0, r, -100.0, r),
                ],
                &[
                    circle(14.0, 0.0),
                    path(&[
                        line(-100.0, -ro, 0.0, -ro),
                        arc(ro, -FRAC_PI_2, PI),
                        line(0.0, ro, -100.0, ro),
                    ]),
                    path(&[
                        line(-100.0, 18.0, xk, 18.0),
                        arc(ro, -ak, 2.0 * ak + TAU),
                        line(xk, -18.0, -100.0, -18.0),
                    ]),
                ],
            )
        }
    }
}

fn init(mem: &mut Mem, c: &consim_road_config_t) -> Result<*mut consim_road_t, i32> {
    let mut h = null_mut();
    // SAFETY: mem is aligned and CONSIM_ROAD_FOOTPRINT bytes; c and &mut h are valid.
    let s = unsafe { consim_road_init(mem.0.as_mut_ptr().cast(), mem.0.len(), c, &mut h) };
    if s == CONSIM_STATUS_OK {
        Ok(h)
    } else {
        Err(s as i32)
    }
}

#[test]
fn described_roads_give_the_presets_features_bit_for_bit() {
    for s in Scenario::ALL {
        // Every preset arc is centred at the origin, where `arc` leaves it.
        let c = described(s);
        let mut mem = Mem([0; CONSIM_ROAD_FOOTPRINT]);
        let road = init(&mut mem, &c).unwrap_or_else(|e| panic!("{s:?}: init {e}"));
        let cfg = s.config();
        let f = Features::new(&cfg).unwrap();
        for seed in 0..3u64 {
            let mut w = World::new(&cfg).unwrap();
            w.reset(seed);
            let mut e = Expert::new(&ExpertStyle::default_for(s), seed).unwrap();
            let mut t: Trajectory<[Step; 148]> = Trajectory::new();
            let n = t.record_expert(&mut w, &mut e).unwrap();
            // Expert steps, then the same steps pushed off the road (1.7 m left, 30° turned).
            for shift in [0.0f32, 1.7] {
                let steps: Vec<Step> = t.steps()[..n]
                    .iter()
                    .map(|st| {
                        let mut st = *st;
                        st.ego.y += shift;
                        st.ego.heading += shift * 0.3;
                        st
                    })
                    .collect();
                let ego: Vec<f32> = steps.iter().flat_map(|x| x.ego.to_array()).collect();
                let act: Vec<f32> = steps.iter().flat_map(|x| x.action.to_array()).collect();
                let npc: Vec<f32> = steps.iter().flat_map(|x| x.npc.to_array()).collect();
                let mut got = vec![0.0f32; 5 * n];
                // SAFETY: the arrays and `got` have the lengths passed; `road` is live.
                let st = unsafe {
                    consim_road_features_per_step(
                        road,
                        ego.as_ptr(),
                        ego.len(),
                        act.as_ptr(),
                        act.len(),
                        npc.as_ptr(),
                        npc.len(),
                        n,
                        got.as_mut_ptr(),
                        got.len(),
                    )
                };
                assert_eq!(st, CONSIM_STATUS_OK);
                let mut want = vec![0.0f32; 5 * n];
                f.phi_all(&steps, &mut want).unwrap();
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "{s:?} seed {seed} shift {shift}");
                let mut sum = [0.0f32; 5];
                // SAFETY: as above, `sum` holds 5 floats.
                let st = unsafe {
                    consim_road_features_sum(
                        road,
                        ego.as_ptr(),
                        ego.len(),
                        act.as_ptr(),
                        act.len(),
                        npc.as_ptr(),
                        npc.len(),
                        n,
                        3,
                        n - 2,
                        sum.as_mut_ptr(),
                        5,
                    )
                };
                assert_eq!(st, CONSIM_STATUS_OK);
                assert_eq!(bits(&sum), bits(&f.sum(&steps, 3, n - 2).unwrap()), "{s:?}");
            }
        }
    }
}

#[test]
fn bad_descriptions_are_errors_and_change_nothing() {
    let good = described(Scenario::Merge);
    let mut mem = Mem([0xAB; CONSIM_ROAD_FOOTPRINT]);
    let before = mem.0;
    let cases: Vec<(consim_road_config_t, i32)> = vec![
        (
            {
                let mut c = good;
                c.lanes[1].pieces[1].x1 = f32::NAN;
                c
            },
            CONSIM_STATUS_NON_FINITE as i32,
        ),
        (
            {
                let mut c = good;
                c.borders[0].pieces[0].x1 = 500.0;
                c.borders[0].pieces[0].x0 = 500.0;
                c.borders[0].pieces[0].y0 = 2.0;
                c.borders[0].pieces[0].y1 = 2.0;
                c
            },
            CONSIM_STATUS_INVALID_ARGUMENT as i32,
        ),
        (
            {
                let mut c = good;
                c.lanes[0].n_pieces = 4;
                c
            },
            CONSIM_STATUS_CAPACITY_EXCEEDED as i32,
        ),
        (
            {
                let mut c = good;
                c.n_borders = 5;
                c
            },
            CONSIM_STATUS_CAPACITY_EXCEEDED as i32,
        ),
        (
            {
                let mut c = good;
                c.n_lanes = 0;
                c
            },
            CONSIM_STATUS_INVALID_ARGUMENT as i32,
        ),
        (
            {
                let mut c = good;
                c.lanes[0].pieces[0].kind = 3;
                c
            },
            CONSIM_STATUS_UNKNOWN_ENUM as i32,
        ),
        (
            {
                let mut c = good;
                c.lanes[1] = path(&[
                    line(0.0, 0.0, 1.0, 0.0),
                    consim_road_piece_t {
                        kind: CONSIM_ROAD_PIECE_CIRCLE,
                        ..arc(3.0, 0.0, 0.0)
                    },
                ]);
                c
            },
            CONSIM_STATUS_INVALID_ARGUMENT as i32,
        ),
        (
            {
                let mut c = good;
                c.lanes[1] = path(&[arc(-1.0, 0.0, 1.0)]);
                c
            },
            CONSIM_STATUS_INVALID_ARGUMENT as i32,
        ),
        (
            {
                let mut c = good;
                c.lane_width = f32::INFINITY;
                c
            },
            CONSIM_STATUS_NON_FINITE as i32,
        ),
        (
            {
                let mut c = good;
                c.speed_limit = -1.0;
                c
            },
            CONSIM_STATUS_INVALID_ARGUMENT as i32,
        ),
    ];
    for (i, (c, want)) in cases.iter().enumerate() {
        assert_eq!(init(&mut mem, c).err(), Some(*want), "case {i}");
        assert_eq!(mem.0, before, "case {i}");
    }
    let mut h = null_mut();
    // SAFETY: NULL config is the case under test; the other pointers are valid.
    let s = unsafe {
        consim_road_init(
            mem.0.as_mut_ptr().cast(),
            mem.0.len(),
            std::ptr::null(),
            &mut h,
        )
    };
    assert_eq!(s, CONSIM_STATUS_NULL_POINTER);
    assert!(h.is_null() && mem.0 == before);
    assert!(init(&mut mem, &good).is_ok());
}

/// The fixed-size arrays of `consim_road_features_step` and `_sum` come with their lengths
/// (ABI 4): each wrong length gives `CONSIM_STATUS_DIMENSION_MISMATCH` and writes nothing
/// (neither the output nor the road), while the right lengths give the features of the same
/// step that `consim_road_features_per_step` computes (an independent path through the road).
#[test]
fn wrong_step_lengths_are_rejected_and_change_nothing() {
    let mut mem = Mem([0; CONSIM_ROAD_FOOTPRINT]);
    let road = init(&mut mem, &described(Scenario::Overtaking)).expect("init");
    let (ego, act, npc) = (
        [10.0f32, 1.5, 0.1, 20.0],
        [0.05f32, 0.5],
        [30.0f32, 0.0, 0.0, 25.0],
    );
    let mut want = [0.0f32; 5];
    // SAFETY: one step of each array, `want` 5 floats; `road` live.
    let st = unsafe {
        consim_road_features_per_step(
            road,
            ego.as_ptr(),
            4,
            act.as_ptr(),
            2,
            npc.as_ptr(),
            4,
            1,
            want.as_mut_ptr(),
            5,
        )
    };
    assert_eq!(st, CONSIM_STATUS_OK);
    let road_before = mem.0;
    // (ego_len, action_len, npc_len, out_len) of every case; the first is the right one.
    let cases = [
        (4, 2, 4, 5),
        (3, 2, 4, 5),
        (5, 2, 4, 5),
        (4, 1, 4, 5),
        (4, 3, 4, 5),
        (4, 2, 0, 5),
        (4, 2, 4, 4),
        (4, 2, 4, 6),
    ];
    for (i, &(el, al, nl, ol)) in cases.iter().enumerate() {
        // Long enough for every length tried; the sentinel shows what was written.
        let (e, a, n) = (pad(&ego), pad(&act), pad(&npc));
        let mut out = [-7.0f32; 8];
        // SAFETY: every array holds 8 floats ≥ its length; `road` live.
        let st = unsafe {
            consim_road_features_step(
                road,
                e.as_ptr(),
                el,
                a.as_ptr(),
                al,
                n.as_ptr(),
                nl,
                out.as_mut_ptr(),
                ol,
            )
        };
        if i == 0 {
            assert_eq!(st, CONSIM_STATUS_OK);
            assert_eq!(out[..5], want, "right lengths");
            assert_eq!(out[5..], [-7.0; 3], "wrote past out_len");
        } else {
            assert_eq!(st, CONSIM_STATUS_DIMENSION_MISMATCH, "case {i}");
            assert_eq!(out, [-7.0; 8], "case {i}: output written");
        }
        assert_eq!(mem.0, road_before, "case {i}: road changed");
    }
    for ol in [0usize, 4, 6] {
        let mut out = [-7.0f32; 8];
        // SAFETY: one step of each array, `out` 8 floats ≥ ol; `road` live.
        let st = unsafe {
            consim_road_features_sum(
                road,
                ego.as_ptr(),
                4,
                act.as_ptr(),
                2,
                npc.as_ptr(),
                4,
                1,
                0,
                1,
                out.as_mut_ptr(),
                ol,
            )
        };
        assert_eq!(st, CONSIM_STATUS_DIMENSION_MISMATCH, "sum out_len {ol}");
        assert_eq!(out, [-7.0; 8]);
    }
}

/// `v` followed by zeros, 8 floats.
fn pad(v: &[f32]) -> [f32; 8] {
    let mut p = [0.0; 8];
    p[..v.len()].copy_from_slice(v);
    p
}
