//! The figures, as SVG: what the seed paper shows in Figs. 4, 9 and 10.

pub mod calibration;
pub mod kappa;
pub mod track;
pub mod validation;
