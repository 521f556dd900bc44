//! Cholesky, triangular solves and log-determinant on arbitrary matrices: never panic; when
//! the factorisation succeeds, `L Lᵀ` reproduces the (symmetrised) input.
#![no_main]

use consim_core::math::linalg::{cholesky, log_det_cholesky, solve_lower};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: (u8, Vec<f32>)| {
    let (n, v) = input;
    let n = (n as usize % 9) + 1;
    if v.len() < n * n {
        return;
    }
    let a = &v[..n * n];
    let mut l = vec![0.0f32; n * n];
    if cholesky(a, n, &mut l).is_ok() {
        let scale = a.iter().fold(1.0f32, |m, x| m.max(x.abs()));
        for i in 0..n {
            for j in 0..=i {
                let s: f32 = (0..=j).map(|k| l[i * n + k] * l[j * n + k]).sum();
                if scale < 1e15 {
                    assert!((s - a[i * n + j]).abs() <= 1e-3 * scale, "L Lᵀ != A");
                }
            }
        }
        let _ = log_det_cholesky(&l, n);
        let mut b = vec![1.0f32; n];
        let _ = solve_lower(&l, n, &mut b);
    }
});
