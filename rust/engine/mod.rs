//! The modal-exponent engine for parameter families (issue 22): the
//! response `x_i(t; p) = sum_j Re(c_ij(p) e^(lambda_j(p) t))` of a family
//! with simple eigenvalues, bounded over pieces of its box from verified
//! second-order forms of the eigenvalues and coefficients, with no time
//! stepping (see docs/algorithms.md, "The modal engine").

pub mod affine;
pub mod complex;
pub mod eigen;
pub mod envelope;
pub mod exponent;
pub mod narrow;
