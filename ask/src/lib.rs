//! `consim-ask`: a person answers the learner's preference queries in a browser (issue 19).
//!
//! A host tool (std) over the core's [`consim_core::learn::Learner`] with the C API's
//! default configuration, so the page asks exactly what `consim_learner_*` would
//! ([`session`]); a small HTTP/1.1 server on 127.0.0.1 ([`http`], [`server`]); the answers in
//! a JSON Lines journal, fsync'd before the next query is shown and replayed on start
//! ([`journal`]). The page (HTML, JS, CSS) is embedded in the binary.

pub mod http;
pub mod journal;
pub mod server;
pub mod session;
