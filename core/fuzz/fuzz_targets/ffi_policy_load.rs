//! Drives `consim_policy_load` with arbitrary buffers: raw bytes, or a valid save with bytes
//! changed, (sometimes) truncated and (half of the time) its CRC-32 recomputed so that the
//! checks behind the checksum are reached. A failed load must leave the policy's memory
//! bit-identical; a successful one must save back the same bytes and give finite actions
//! inside the action box.
#![no_main]

use consim::policy::*;
use consim::status::consim_status_t::*;
use consim_core::learn::crc32;
use libfuzzer_sys::fuzz_target;

fn policy(mem: &mut [u64], seed: u64) -> *mut consim_policy_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    unsafe {
        assert_eq!(
            consim_policy_config_default(3, 2, 6, 2, c.as_mut_ptr()),
            CONSIM_STATUS_OK
        )
    };
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    c.seed = seed;
    c.action_low[1] = -3.0;
    c.action_high[1] = 2.0;
    let mut h = std::ptr::null_mut();
    // SAFETY: `mem` is aligned and large enough (checked by init).
    let s = unsafe { consim_policy_init(mem.as_mut_ptr().cast(), mem.len() * 8, &c, &mut h) };
    assert_eq!(s, CONSIM_STATUS_OK);
    h
}

fn save(h: *mut consim_policy_t) -> Vec<u8> {
    let mut n = 0usize;
    // SAFETY: valid handle and pointers.
    unsafe { assert_eq!(consim_policy_save_size(h, &mut n), CONSIM_STATUS_OK) };
    let mut b = vec![0u8; n];
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            consim_policy_save(h, b.as_mut_ptr(), n, &mut n),
            CONSIM_STATUS_OK
        )
    };
    b
}

fuzz_target!(|data: &[u8]| {
    let mut src_mem = vec![0u64; 256];
    let mut buf = save(policy(&mut src_mem, 1));
    if let Some((&mode, rest)) = data.split_first() {
        if mode & 1 == 0 {
            buf = rest.to_vec();
        } else {
            for (i, &d) in rest.iter().enumerate() {
                let n = buf.len().max(1);
                if let Some(b) = buf.get_mut((i * 131 + usize::from(d)) % n) {
                    *b ^= d;
                }
            }
            if mode & 2 != 0 {
                buf.truncate(buf.len().saturating_sub(usize::from(mode >> 3)));
            }
            if mode & 4 != 0 && buf.len() >= 4 {
                let n = buf.len();
                let crc = crc32(&buf[..n - 4]);
                buf[n - 4..].copy_from_slice(&crc.to_le_bytes());
            }
        }
    }
    let mut mem = vec![0u64; 256];
    let h = policy(&mut mem, 2);
    let before = mem.clone();
    // SAFETY: valid handle and buffer.
    let s = unsafe { consim_policy_load(h, buf.as_ptr(), buf.len()) };
    if s != CONSIM_STATUS_OK {
        assert_eq!(mem, before, "a failed load changed the policy");
        return;
    }
    assert_eq!(save(h), buf, "a loaded policy saves what it read");
    let x = [0.5f32, -2.0, 30.0];
    let mut u = [0.0f32; 2];
    // SAFETY: valid handle and arrays.
    let s = unsafe { consim_policy_act(h, x.as_ptr(), 3, u.as_mut_ptr(), 2) };
    if s == CONSIM_STATUS_OK {
        let (lo, hi) = (
            f32::from_le_bytes(buf[44..48].try_into().unwrap()),
            f32::from_le_bytes(buf[52..56].try_into().unwrap()),
        );
        assert!(u[0] >= lo && u[0] <= hi, "action outside its bounds");
        assert!(u.iter().all(|v| v.is_finite()));
    } else {
        assert_eq!(s, CONSIM_STATUS_NON_FINITE);
    }
});
