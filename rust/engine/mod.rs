//! The modal-exponent engine for parameter families (issue 22), being built:
//! complex intervals, and verified models of the eigenvalues and of the
//! response's coefficients over pieces of a box, so far. Each response term
//! `c_ij(p) e^(lambda_j(p) t)` is to be bounded from these models with no
//! time stepping (see docs/algorithms.md).

pub mod complex;
pub mod eigen;
