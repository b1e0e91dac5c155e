//! Free forms are `other`, primitives stay primitives (the misfit rule of
//! `primitives/acceptance.rs`), and exact fits of sparse tessellations are told apart by their
//! face normals (`primitives/selection.rs`).

mod common;

use std::f64::consts::TAU;

use common::analytic::{cylinder, plane, Tessellation};
use common::rng::Rng;
use common::segmentation::grid;
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::fitting::PrimitiveType;
use curvhist_core::primitives::{
    detect, vertex_noise::jet_noise_sigma, CurvatureView, PrimitiveOptions, RegionPrimitive,
};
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

/// A gently curved free-form height field over a 40 x 40 grid of unit cells (a bump beside
/// a shallow saddle: no plane, sphere, cylinder, cone or torus), with Gaussian noise of
/// `sigma` cells along z. Its amplitude (about 0.6 cells) keeps 80% of the vertices within
/// the adaptive tolerance of the best primitive, which accepted it before the misfit rule.
fn free_form_patch(sigma: f64, seed: u64) -> Mesh {
    let n = 40;
    let mut rng = Rng::new(seed);
    grid(n, n, |i, j| {
        let (x, y) = (i as f64, j as f64);
        let (u, v) = (x / n as f64 - 0.5, y / n as f64 - 0.5);
        let bump = 1.2 * (-((u - 0.15).powi(2) + v * v) / 0.02).exp();
        let saddle = 1.5 * (u * u - v * v) + 2.0 * u * v * v;
        [x, y, bump + saddle + sigma * rng.gaussian()]
    })
}

#[test]
fn a_noisy_free_form_patch_is_other() {
    for seed in 0..3 {
        let found = one_region(&free_form_patch(0.05, seed));
        assert_eq!(found.kind, PrimitiveType::Other, "seed {seed}: {}", found.type_reason);
        assert!(found.type_reason.contains("structured residuals"), "{}", found.type_reason);
    }
}

#[test]
fn noisy_planes_and_cylinders_stay_primitives() {
    for seed in 0..3 {
        for sigma in [0.05, 0.15, 0.3] {
            let flat =
                plane(40.0, 40, Tessellation::Irregular { seed }).with_normal_noise(sigma, seed);
            let found = one_region(&flat.mesh);
            assert_eq!(found.kind, PrimitiveType::Plane, "plane {sigma} {}", found.type_reason);
            let tube =
                cylinder(8.0, 30.0, 48, 36, Tessellation::Uniform).with_normal_noise(sigma, seed);
            let found = one_region(&tube.mesh);
            assert_eq!(found.kind, PrimitiveType::Cylinder, "tube {sigma} {}", found.type_reason);
            assert!(found.misfit_ratio < 2.0, "{sigma}: ratio {}", found.misfit_ratio);
        }
    }
}

#[test]
fn the_vertex_noise_is_the_injected_noise_on_primitives_and_free_forms() {
    // Injected sigma 0.1 mean edges: the local-quadric estimate within 15%, on a plane and
    // a cylinder as on the free form (whose fitted primitives' residuals are 4-8x larger).
    let tube = cylinder(8.0, 30.0, 48, 36, Tessellation::Uniform).with_normal_noise(0.1, 7);
    let bump = free_form_patch(0.1, 7);
    let flat = plane(40.0, 40, Tessellation::Irregular { seed: 7 }).with_normal_noise(0.1, 7);
    for (name, mesh) in [("tube", &tube.mesh), ("bump", &bump), ("plane", &flat.mesh)] {
        let topology = Topology::build(mesh);
        let c = curvature::compute(mesh, &topology, &CurvatureOptions::default()).unwrap();
        let e = topology.mean_edge_length;
        let sigma = if name == "bump" { 0.1 } else { 0.1 * e };
        let estimate = jet_noise_sigma(mesh, &topology, &c.normals);
        assert!((estimate / sigma - 1.0).abs() < 0.15, "{name}: {estimate} vs {sigma}");
    }
}

/// The wall of a hole as a sparse CAD export makes it: one row of `segments` quads (two
/// triangles each) between two circles, coordinates rounded to float32.
fn hole_wall(radius: f64, height: f64, segments: usize) -> Mesh {
    let round = |x: f64| x as f32 as f64;
    let mut vertices = Vec::new();
    for z in [0.0, height] {
        for k in 0..segments {
            let phi = TAU * k as f64 / segments as f64;
            vertices.push([round(40.0 + radius * phi.cos()), round(45.0 + radius * phi.sin()), z]);
        }
    }
    let s = segments as u32;
    let faces = (0..s)
        .flat_map(|k| {
            let next = (k + 1) % s;
            [[k, next, s + next], [k, s + next, s + k]]
        })
        .collect();
    Mesh::new(vertices, faces).unwrap()
}

#[test]
fn a_sparse_hole_wall_is_a_cylinder_not_the_sphere_through_its_circles() {
    for (radius, height) in [(5.7, 12.7), (3.0, 4.0), (10.0, 25.0)] {
        let found = one_region(&hole_wall(radius, height, 24));
        assert_eq!(found.kind, PrimitiveType::Cylinder, "r {radius}: {}", found.type_reason);
    }
}

/// A fillet band of a torus as gmsh tessellates a thin one (gmsh_RookTargetv12's: ring 70,
/// tube 0.9): one row of quads between two circles of `segments` vertices over 40 degrees of
/// the tube, every tenth quad split at a vertex of the torus in its middle (5% interior
/// vertices), the others in two triangles.
fn fillet_band(segments: usize) -> Mesh {
    let (major, minor) = (70.0, 0.9);
    let at = |phi: f64, theta: f64| {
        let rho = major + minor * phi.cos();
        [rho * theta.cos(), rho * theta.sin(), minor * phi.sin()]
    };
    let theta = |k: f64| TAU * k / segments as f64;
    let half = 20f64.to_radians();
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    for phi in [-half, half] {
        vertices.extend((0..segments).map(|k| at(phi, theta(k as f64))));
    }
    let s = segments as u32;
    let mut faces = Vec::new();
    for k in 0..s {
        let (a, b, c, d) = (k, (k + 1) % s, s + (k + 1) % s, s + k);
        if k % 10 == 0 {
            let m = vertices.len() as u32;
            vertices.push(at(0.0, theta(k as f64 + 0.5)));
            faces.extend([[a, b, m], [b, c, m], [c, d, m], [d, a, m]]);
        } else {
            faces.extend([[a, b, c], [a, c, d]]);
        }
    }
    Mesh::new(vertices, faces).unwrap()
}

#[test]
fn a_thin_fillet_band_is_a_torus_not_the_sphere_through_its_two_circles() {
    // The sphere through the two circles holds 95% of the vertices exactly (median residual
    // zero) but not the interior ones: no exact fit, so the torus is chosen, not a sphere
    // that the misfit rule then rejects as "other".
    let found = one_region(&fillet_band(600));
    assert_eq!(found.kind, PrimitiveType::Torus, "{}", found.type_reason);
}
