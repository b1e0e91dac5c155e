//! The one support module of the core's integration tests (`mod common;` in each test file):
//! the deterministic random numbers, analytic surfaces with exact curvature, constructed
//! histogram mixtures, small meshes for repair and segmentation.
#![allow(dead_code)]

pub mod analytic;
pub mod histogram;
pub mod repair;
pub mod rng;
pub mod segmentation;
