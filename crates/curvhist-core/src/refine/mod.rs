//! Fit-verified refinement of the segmentation (issue 9).

pub mod split;
