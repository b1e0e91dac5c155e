//! curvhist-core: curvature histograms of triangle meshes (pure Rust, no Python).
//!
//! The pipeline, one module a stage, data flowing one way:
//!
//! | stage | module | paper |
//! |---|---|---|
//! | validated mesh and repair (weld, degenerate faces, orientation) | [`mesh`], [`repair`] | - |
//! | topology (one-ring CSR, face adjacency, boundary, edge length) | [`topology`] | - |
//! | vertex normals | [`normals`] | eq. 3 needs them |
//! | principal curvatures (Beniere et al.) | [`curvature`] | Sec. 2.1, eq. 1, 3 |
//! | normalized KDE histograms | [`histogram`] | Sec. 3.1, eq. 4-5 |
//! | peaks, valleys, statistics | [`analysis`] | Sec. 3.2.1, eq. 6 |
//! | Gaussian mixture started from valleys, refined by EM | [`mixture`] | Sec. 3.2.2 |
//! | segmentation: valley thresholds, region growing, recursion, edge faces handed back | [`segmentation`] | Sec. 4.1 |
//! | robust primitive fitting (LM + Huber IRLS) | [`fitting`] | - |
//! | primitive type detection, tolerances, noise per region | [`primitives`] | Sec. 4.2, eq. 7-9 |
//! | quality: mixture and region deviations, verdict | [`quality`] | Sec. 4.3, 5.4, eq. 10-11 |
//!
//! Conventions: outward normals, convex curvature positive (a sphere of radius r gives +1/r),
//! `kmin <= kmax`; a vertex whose curvature cannot be estimated gets NaN.

pub mod analysis;
pub mod cancel;
pub mod curvature;
pub mod error;
pub mod fitting;
pub mod histogram;
pub mod linalg;
pub mod mesh;
pub mod mixture;
pub mod normal_filter;
pub mod normals;
pub mod primitives;
pub mod quality;
pub mod refine;
pub mod repair;
pub mod robust;
pub mod segmentation;
pub mod topology;
pub mod union_find;
pub mod vec3;
mod weld;

pub use error::{Error, Result};
pub use mesh::Mesh;
pub use vec3::Vec3;
