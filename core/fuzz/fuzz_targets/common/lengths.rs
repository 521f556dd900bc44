//! Length arguments drawn from the fuzz input (ABI 4's `*_len` of fixed-size arrays): mostly
//! the right value, sometimes one short, one over or 0. Shared by the targets through
//! `#[path]` (each target is its own binary).

/// The length to pass for an array of `want` elements, chosen by `b`: `want` for 5 of 8
/// values, `want − 1`, `want + 1` or 0 for the rest (the caller's buffer holds `want + 1`).
pub fn drawn(b: u8, want: usize) -> usize {
    match b % 8 {
        0 => want.saturating_sub(1),
        1 => want + 1,
        2 => 0,
        _ => want,
    }
}
