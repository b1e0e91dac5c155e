//! The model selection of `primitives/selection.rs` on regions whose types fit alike within
//! the noise: the right type must still be taken.

mod common;

use common::analytic::{cylinder, Tessellation};
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::fitting::PrimitiveType;
use curvhist_core::primitives::{detect, CurvatureView, PrimitiveOptions, RegionPrimitive};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

/// The primitive of a mesh taken as one region (curvature at 3 rings, the pipeline's scale).
fn one_region(mesh: &Mesh) -> RegionPrimitive {
    let topology = Topology::build(mesh);
    let options = CurvatureOptions { rings: 3, ..Default::default() };
    let c = curvature::compute(mesh, &topology, &options).unwrap();
    let view = CurvatureView::of(&c, 3);
    let labels = vec![0i64; mesh.face_count()];
    detect(mesh, &topology, &view, &labels, &PrimitiveOptions::default()).unwrap().remove(0)
}

/// A short wide band of a cylinder (radius 60, height 8, edges about 1.3, like the outer rim
/// of a flange) lies within 0.13 of the sphere of radius 60 through its middle circle: under
/// noise of 0.15-0.3 edges a sphere fits its vertices about as well, and having one parameter
/// less it passed the F test as the "simpler" type, though a sphere is no special case of a
/// cylinder. The information criterion between the two non-nested types, on the full sample,
/// takes the cylinder (the sphere on 8 of these 12 cases before).
#[test]
fn a_short_wide_cylinder_band_is_a_cylinder_not_a_sphere() {
    let band = cylinder(60.0, 8.0, 290, 6, Tessellation::Uniform);
    let mut wrong = Vec::new();
    for sigma in [0.15, 0.2, 0.3] {
        for seed in 0..4 {
            let found = one_region(&band.with_normal_noise(sigma, seed).mesh);
            if found.kind != PrimitiveType::Cylinder {
                wrong.push(format!("sigma {sigma} seed {seed}: {}", found.type_reason));
            }
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}
