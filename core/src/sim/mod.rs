//! ConSim, the driving simulator of the thesis (chapter 3, "Conduite-Simulateur"): kinematic
//! cars ([`vehicle`]), the five scenario roads ([`road`], [`scenario`]), IDM-driven NPCs with
//! scripted routes ([`npc`]), box collision ([`collision`]), scripted experts ([`expert`]),
//! the Gym-like world ([`world`]) and fixed-capacity trajectories ([`trajectory`]).
//!
//! ```
//! use consim_core::sim::{Expert, ExpertStyle, Scenario, Step, Trajectory, World};
//! use consim_core::features::Features;
//! let cfg = Scenario::Overtaking.config();
//! let mut world = World::new(&cfg).unwrap();
//! world.reset(7);
//! let mut expert = Expert::new(&ExpertStyle::default_for(Scenario::Overtaking), 7).unwrap();
//! let mut traj: Trajectory<[Step; 148]> = Trajectory::new();
//! let n = traj.record_expert(&mut world, &mut expert).unwrap();
//! assert_eq!(n, 148);
//! assert!(world.completed() && !world.collided());
//! let phi = Features::new(&cfg).unwrap().sum(traj.steps(), 0, n).unwrap();
//! assert!(phi.iter().all(|v| v.is_finite()));
//! ```

pub mod collision;
pub mod expert;
pub mod npc;
pub mod road;
pub mod scenario;
pub mod trajectory;
pub mod vehicle;
pub mod world;

/// `x` limited to `[lo, hi]` as `x.max(lo).min(hi)`: unlike `f32::clamp` it has no panic
/// path for run-time bounds (the firmware's no-panic proof); NaN gives `lo`.
#[inline]
pub(crate) fn clamp_to(x: f32, lo: f32, hi: f32) -> f32 {
    x.max(lo).min(hi)
}

pub use expert::{Expert, ExpertStyle};
pub use scenario::{Observation, Scenario, ScenarioConfig};
pub use trajectory::{Step, Trajectory};
pub use vehicle::{Action, State, VehicleParams};
pub use world::{StepInfo, World};
