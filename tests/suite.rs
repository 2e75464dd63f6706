//! The integration tests as one binary.
//!
//! Every test binary links the optimised crate and its dependencies again:
//! four binaries cost four such links and four copies of the generic code
//! they share. One binary that holds the four files as modules builds them
//! once (issue 21, item 10).
//!
//! One part alone: `cargo test --profile ci --test suite properties::`, or its own
//! binary, which `cargo test` skips unless named: `cargo test --profile ci --test properties`.

#[path = "expm.rs"]
mod expm;
#[path = "itf1788/main.rs"]
mod itf1788;
#[path = "properties.rs"]
mod properties;
#[path = "rounding.rs"]
mod rounding;
