//! Order-2 Taylor models in the parameters p of A(p), for the responses
//! x(t; p) = exp(A(p) t) X0 over a whole parameter box.
//!
//! An interval matrix forgets that its entries move together with p; a
//! Taylor model keeps that link through products and squarings, and only
//! the dropped terms of degree 3 and 4, bounded by magnitudes over the box,
//! and the roundings go into its remainder bound. [`model`] gives the
//! arithmetic and its rounding argument, [`series`] the exponential,
//! [`response`](mod@response) the chain of time steps and the projection to the states,
//! [`quadratic`] the bounds of the models' quadratics over boxes, and
//! [`faces`] those of the models over the faces of their box.

pub mod faces;
pub mod model;
pub mod quadratic;
pub mod response;
pub mod series;

pub use response::{response, Problem, Response};
