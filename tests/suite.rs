//! The integration tests as one binary.
//!
//! Under `cargo test --release` every test binary links the optimised crate and
//! its dependencies again, with link-time optimisation: four binaries cost four
//! such links and four copies of the generic code they share. One binary that
//! holds the four files as modules builds them once (issue 21, item 10).
//!
//! One part alone: `cargo test --release --test suite properties::`, or its own
//! binary, which `cargo test` skips unless named: `cargo test --release --test properties`.

#[path = "expm.rs"]
mod expm;
#[path = "itf1788/main.rs"]
mod itf1788;
#[path = "properties.rs"]
mod properties;
#[path = "rounding.rs"]
mod rounding;
