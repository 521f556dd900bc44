//! Numerics shared by every module: stable scalar functions ([`special`]), deterministic
//! reduction kernels ([`kernel`]) and small dense linear algebra on caller buffers
//! ([`linalg`]).
//!
//! All transcendental functions are `libm`'s, called directly (never through a float trait
//! whose `std` path a dev-dependency could switch on), so that results are bit-identical
//! across targets.

pub mod kernel;
pub mod linalg;
pub mod special;
