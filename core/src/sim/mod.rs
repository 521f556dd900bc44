//! ConSim, the driving simulator of the thesis (chapter 3, "Conduite-Simulateur"), on any
//! [`crate::road::Road`]: kinematic cars ([`vehicle`]), IDM-driven NPCs on a route ([`npc`]),
//! box collision ([`collision`]), scripted experts ([`expert`]), the description of a world
//! ([`config`]: road, routes, goal, constants), the Gym-like world ([`world`]) and
//! fixed-capacity trajectories ([`trajectory`]). The five thesis scenarios are presets of a
//! world's description, in the `scenario` module above this one.

pub mod collision;
pub mod config;
pub mod expert;
pub mod npc;
pub mod trajectory;
pub mod vehicle;
pub mod world;

pub use config::{ExpertRule, Goal, Observation, WorldConfig, WorldSource};
pub use expert::{Expert, ExpertStyle};
pub use trajectory::{Step, Trajectory};
pub use vehicle::{Action, State, VehicleParams};
pub use world::{StepInfo, World};
