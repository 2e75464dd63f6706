//! The integration tests, compiled into the crate's unit-test binary.
//!
//! rust/lib.rs includes this file under `#[cfg(test)]`: one build of the
//! crate serves both kinds of test, where a test binary of its own compiled
//! the crate's generic code again (issue 21, item 10). The files use the
//! public API only, through the crate's name, as an outside crate would.
//!
//! One part alone: `cargo test --profile ci --lib suite::properties::`, or
//! its own binary, which `cargo test` skips unless named:
//! `cargo test --profile ci --test properties`.

#[path = "expm.rs"]
mod expm;
#[path = "itf1788/main.rs"]
mod itf1788;
#[path = "properties.rs"]
mod properties;
#[path = "rounding.rs"]
mod rounding;
