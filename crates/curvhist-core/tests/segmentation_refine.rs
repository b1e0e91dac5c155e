//! Fit-verified refinement (`refine`) on meshes built in code, each a case where the
//! histogram segmentation's regions are wrong in a known way: a plane of sliver triangles cut
//! into a patchwork, one cylinder split into two half-cylinders, a tangent plane-fillet-plane
//! blend with noise whose proposed boundaries bleed two face rows across. Plus determinism
//! across thread counts and invariance under rigid motion and uniform scale.

mod common;

use common::segmentation::{grid, worst_purity};
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::fitting::PrimitiveType;
use curvhist_core::normals::NormalWeighting;
use curvhist_core::refine::{refine_labels, RefineOptions};
use curvhist_core::segmentation::{segment, SegmentationOptions};
use curvhist_core::topology::Topology;
use curvhist_core::{Mesh, Vec3};

fn refine(mesh: &Mesh, labels: &[i32]) -> curvhist_core::refine::Refinement {
    let topology = Topology::build(mesh);
    let options = CurvatureOptions { rings: 2, normal_weighting: NormalWeighting::Max };
    let curvature = curvature::compute(mesh, &topology, &options).expect("curvature");
    refine_labels(mesh, &topology, &curvature, 2, labels, &RefineOptions::default())
        .expect("refinement")
}

fn region_count(labels: &[i32]) -> usize {
    let mut l = labels.to_vec();
    l.sort_unstable();
    l.dedup();
    l.len()
}

#[test]
fn sliver_plane_patchwork_becomes_one_plane() {
    // A 100 x 100 square as 2 x 40 slivers (each 2.5 wide, 100 long), proposed as 5 patches.
    let mesh = grid(1, 40, |i, j| [2.5 * j as f64, 100.0 * i as f64, 0.0]);
    let labels: Vec<i32> = (0..mesh.face_count()).map(|f| (f / 16) as i32).collect();
    assert_eq!(region_count(&labels), 5);
    let refined = refine(&mesh, &labels);
    assert_eq!(region_count(&refined.labels), 1, "{:?}", refined.labels);
    assert_eq!(refined.kinds, vec![PrimitiveType::Plane]);
}

#[test]
fn two_half_cylinders_become_one_cylinder() {
    let (around, along, radius) = (48, 16, 10.0);
    let mesh = grid(along, around, |i, j| {
        let t = std::f64::consts::TAU * j as f64 / around as f64;
        [radius * t.cos(), radius * t.sin(), 1.5 * i as f64]
    });
    // Columns j < around / 2 are one half (the seam at j = around is not welded: an open
    // sheet of a full turn, two B-rep half faces).
    let labels: Vec<i32> =
        (0..mesh.face_count()).map(|f| i32::from((f / 2) % around >= around / 2)).collect();
    let refined = refine(&mesh, &labels);
    assert_eq!(region_count(&refined.labels), 1);
    assert_eq!(refined.kinds, vec![PrimitiveType::Cylinder]);
}

/// A plane, a tangent quarter-cylinder fillet of radius 6 and a second plane (convex rounded
/// edge), extruded along y; vertices moved along the normal by Gaussian noise of `noise` mean
/// edges (fixed pseudo-random sequence). Returns the mesh and the true part of every face.
fn blend(noise: f64) -> (Mesh, Vec<i32>) {
    let (h, radius, flat) = (0.5, 6.0, 12.0);
    let arc = (std::f64::consts::FRAC_PI_2 * radius / h).round() as usize;
    let run = (flat / h) as usize;
    let cols = 2 * run + arc;
    let profile = |j: usize| -> (f64, f64, [f64; 2]) {
        if j <= run {
            (-flat + h * j as f64, 0.0, [0.0, 1.0])
        } else if j <= run + arc {
            let t = std::f64::consts::FRAC_PI_2 * (j - run) as f64 / arc as f64;
            (radius * t.sin(), -radius + radius * t.cos(), [t.sin(), t.cos()])
        } else {
            (radius, -radius - h * (j - run - arc) as f64, [1.0, 0.0])
        }
    };
    let mut state = 12345u64;
    let mut gauss = move || {
        let mut uniform = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (u, v) = (uniform(), uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let rows = 30;
    let mut points = vec![[0.0; 3]; (rows + 1) * (cols + 1)];
    for i in 0..=rows {
        for j in 0..=cols {
            let (x, z, n) = profile(j);
            let d = noise * h * gauss();
            points[i * (cols + 1) + j] = [x + d * n[0], h * i as f64, z + d * n[1]];
        }
    }
    let mesh = grid(rows, cols, |i, j| points[i * (cols + 1) + j]);
    let part = |j: usize| -> i32 {
        if j < run {
            0
        } else if j < run + arc {
            1
        } else {
            2
        }
    };
    let truth = (0..mesh.face_count()).map(|f| part((f / 2) % cols)).collect();
    (mesh, truth)
}

#[test]
fn bleeding_tangent_blend_keeps_its_three_primitives() {
    const BLEED: usize = 1;
    let (mesh, truth) = blend(0.05);
    let cols = (mesh.face_count() / 2) / 30;
    // The proposal: the fillet region reaches BLEED face columns into each plane.
    let (run, arc) = (24, (std::f64::consts::FRAC_PI_2 * 6.0 / 0.5).round() as usize);
    let proposed: Vec<i32> = (0..mesh.face_count())
        .map(|f| {
            let j = (f / 2) % cols;
            if j + BLEED < run {
                0
            } else if j < run + arc + BLEED {
                1
            } else {
                2
            }
        })
        .collect();
    let before = worst_purity(&proposed, &truth);
    assert!(before < 0.95, "proposal purity {before}");
    let refined = refine(&mesh, &proposed);
    assert_eq!(region_count(&refined.labels), 3);
    // At noise 0.05 the first face column off a tangent line lies within about one sigma of
    // both primitives: the refinement keeps the three primitives and their types and does not
    // make the borders worse by more than 1% (moving them back: tests/refine_boundary.rs).
    let purity = worst_purity(&refined.labels, &truth);
    assert!(purity >= before - 0.01, "worst purity {before} -> {purity}");
    let mut kinds = refined.kinds.clone();
    kinds.sort();
    assert_eq!(kinds, vec![PrimitiveType::Plane, PrimitiveType::Plane, PrimitiveType::Cylinder]);
}

fn segment_labels(mesh: &Mesh) -> Vec<i32> {
    let topology = Topology::build(mesh);
    segment(mesh, &topology, &SegmentationOptions::default()).expect("segmentation").labels
}

#[test]
fn refined_segmentation_does_not_depend_on_the_thread_count() {
    let (mesh, _) = blend(0.15);
    let runs: Vec<Vec<i32>> = [1, 2, 3]
        .iter()
        .map(|&threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| segment_labels(&mesh))
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
    assert_eq!(runs[0], runs[2]);
}

#[test]
fn refined_segmentation_is_invariant_under_rigid_motion_and_scale() {
    let (mesh, _) = blend(0.05);
    let (c, s) = (0.6f64, 0.8f64);
    let moved: Vec<Vec3> = mesh
        .vertices()
        .iter()
        .map(|p| {
            let q = [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]];
            [3.7 * q[0] + 100.0, 3.7 * q[2] - 40.0, -3.7 * q[1] + 7.0]
        })
        .collect();
    let other = Mesh::new(moved, mesh.faces().to_vec()).unwrap();
    assert_eq!(segment_labels(&mesh), segment_labels(&other));
}
