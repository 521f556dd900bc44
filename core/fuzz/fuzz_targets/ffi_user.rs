//! Drives `consim_user_footprint`, `consim_user_init`, `consim_user_answer`,
//! `consim_user_answer_steps` and `consim_user_deinit` with arbitrary configs (NaN, inf,
//! negative, out-of-range `deterministic`), weights, dims, memory sizes and NULL pointers.
//! Checks: a failed init writes neither memory nor handle; a failed answer writes no answer
//! and leaves the user bit-identical (nothing drawn); answers are −1, 0 or +1; a
//! deterministic user with no threshold/mistakes answers the sign of w·ψ.
#![no_main]

use consim::status::consim_status_t::*;
use consim::posterior::CONSIM_ANSWER_CANT_TELL;
use consim::user::*;
use libfuzzer_sys::fuzz_target;

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn pick(sel: u8, raw: f32, nice: f32) -> f32 {
    match sel % 4 {
        0 => nice,
        1 => raw,
        2 => f32::NAN,
        _ => -nice,
    }
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 12 {
        return;
    }
    let (h, rest) = data.split_at(12);
    let x = floats(rest);
    let r = |i: usize| x.get(i).copied().unwrap_or(0.5);
    let mut fp = 0usize;
    // SAFETY: valid out pointer.
    unsafe { assert_eq!(consim_user_footprint(&mut fp), CONSIM_STATUS_OK) };
    assert_eq!(fp, CONSIM_USER_FOOTPRINT);
    // SAFETY: NULL is allowed.
    unsafe { assert_eq!(consim_user_footprint(std::ptr::null_mut()), CONSIM_STATUS_NULL_POINTER) };
    let cfg = consim_user_config_t {
        beta: pick(h[0], r(0), 2.0),
        deterministic: u32::from(h[1] % 3),
        mistake_rate: pick(h[2], r(1), 0.0),
        equal_threshold: pick(h[3], r(2), 0.0),
        myopic_gamma: pick(h[4], r(3), 1.0),
        skip: u32::from((h[1] >> 2) % 3),
        skip_threshold: 0.0,
    };
    let dim = usize::from(h[5] % 20);
    let w: Vec<f32> = (0..dim).map(|i| r(4 + i)).collect();
    let mut mem = vec![0u64; CONSIM_USER_FOOTPRINT / 8 + 1];
    let mem_len = match h[6] % 4 {
        0 => CONSIM_USER_FOOTPRINT - 8,
        _ => CONSIM_USER_FOOTPRINT,
    };
    let before = mem.clone();
    let mut u: *mut consim_user_t = std::ptr::null_mut();
    let nul = h[7];
    // SAFETY: aligned memory of mem_len bytes; w holds dim floats.
    let s = unsafe {
        consim_user_init(
            mem.as_mut_ptr().cast(),
            mem_len,
            if nul & 1 != 0 { std::ptr::null() } else { &cfg },
            if nul & 2 != 0 { std::ptr::null() } else { w.as_ptr() },
            dim,
            u64::from(h[8]),
            &mut u,
        )
    };
    if s != CONSIM_STATUS_OK {
        assert!(u.is_null(), "failed init wrote a handle");
        assert_eq!(mem, before, "failed init wrote memory");
        return;
    }
    assert!(!u.is_null());
    assert!((1..=16).contains(&dim) && cfg.deterministic <= 1);
    let simple = cfg.deterministic == 1 && cfg.mistake_rate == 0.0 && cfg.equal_threshold == 0.0;
    let mut pos = 4 + dim;
    for step in 0..12u8 {
        let mode = h[9].wrapping_add(step.wrapping_mul(h[10] | 1));
        let len = if mode & 0x10 != 0 { usize::from(mode) % 20 } else { dim };
        let take = |p: usize, n: usize| -> Vec<f32> { (0..n).map(|i| r(p + i)).collect() };
        let snapshot = mem.clone();
        let mut a = 7i32;
        let (s, psi) = if mode & 1 == 0 {
            let psi = take(pos, len);
            pos += len;
            // SAFETY: valid handle; psi holds len floats.
            let s = unsafe { consim_user_answer(u, if mode & 0x20 != 0 && step == 0 { std::ptr::null() } else { psi.as_ptr() }, psi.len(), &mut a) };
            (s, Some(psi))
        } else if mode & 0x42 == 0x42 {
            let pa = take(pos, len);
            let pb = take(pos + len, len);
            pos += 2 * len;
            // SAFETY: valid handle; pa and pb hold len floats.
            (unsafe { consim_user_respond(u, pa.as_ptr(), pa.len(), pb.as_ptr(), pb.len(), &mut a) }, None)
        } else {
            let t = 1 + usize::from(mode >> 5) % 3;
            let n = if mode & 0x10 != 0 { len } else { t * dim };
            let pa = take(pos, n);
            let pb = take(pos + n, n);
            pos += 2 * n;
            // SAFETY: valid handle; pa and pb hold n floats.
            (unsafe { consim_user_answer_steps(u, pa.as_ptr(), pb.as_ptr(), n, &mut a) }, None)
        };
        if s != CONSIM_STATUS_OK {
            assert_eq!(a, 7, "failed answer wrote");
            assert_eq!(mem, snapshot, "failed answer changed the user");
            continue;
        }
        assert!((-1..=1).contains(&a) || (a == CONSIM_ANSWER_CANT_TELL && cfg.skip == 1), "answer {a}");
        if let (true, Some(psi)) = (simple, psi) {
            let dotp: f64 = w.iter().zip(&psi).map(|(p, q)| f64::from(*p) * f64::from(*q)).sum();
            if dotp.abs() > 1e-3 * (1.0 + w.iter().zip(&psi).map(|(p, q)| f64::from((p * q).abs())).sum::<f64>()) {
                assert_eq!(a, if dotp > 0.0 { 1 } else { -1 }, "deterministic user w·ψ = {dotp}");
            }
        }
    }
    // SAFETY: valid handle; then a stale one.
    unsafe {
        assert_eq!(consim_user_deinit(u), CONSIM_STATUS_OK);
        let mut a = 7i32;
        let psi = vec![0.0f32; dim];
        assert_eq!(consim_user_answer(u, psi.as_ptr(), dim, &mut a), CONSIM_STATUS_INVALID_HANDLE);
        assert_eq!(a, 7);
    }
});
