//! What the workspace's tests and benches share, defined once: the deterministic random
//! generator ([`Rng`]), the committed fixtures ([`fixtures`]), the paper's regulation of
//! section 5.2 built from `controller::paper` ([`regulation`]) and headless Chromium for the page
//! tests ([`chromium`]).
//!
//! A dev-dependency only: no product crate depends on it at run time. Its functions panic with
//! a message naming the problem (a missing fixture file, a malformed entry), as a test should.

pub mod chromium;
pub mod fixtures;
pub mod regulation;
mod rng;

pub use rng::Rng;
