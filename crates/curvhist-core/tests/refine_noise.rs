//! The refinement's noise sigma (`refine::verify::noise_model`) on an L-shaped part built in
//! code (two planes at a right angle joined by a quarter-cylinder fillet, Gaussian noise along
//! the normal) whose proposal holds one large mixed region (most of both planes and the
//! fillet) beside four narrow one-plane bands: the measured sigma must be the noise of the
//! one-primitive bands, not the misfit of the mixed region that holds most vertices.

mod common;

use common::segmentation::Blend;
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::normals::NormalWeighting;
use curvhist_core::refine::{refine_labels, RefineOptions};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

/// Face size, rows, flat run of each plane and fillet radius.
const H: f64 = 0.5;
const ROWS: usize = 30;
const FLAT: f64 = 8.0;
const RADIUS: f64 = 2.0;
/// Face columns of each plane kept out of the mixed region, as bands of `BAND` columns.
const PURE: usize = 8;
const BAND: usize = 4;

const BLEND: Blend = Blend { h: H, flat: FLAT, radius: RADIUS };

fn columns() -> (usize, usize) {
    (BLEND.run(), BLEND.arc())
}

/// The L part with vertices moved along the normal by Gaussian noise of `noise` x H.
fn l_part(noise: f64, seed: u64) -> Mesh {
    BLEND.mesh(ROWS, noise, seed)
}

/// The proposal: bands of `BAND` face columns on the outer `PURE` columns of each plane, one
/// mixed region for everything between (both planes' inner parts and the fillet).
fn mixed_proposal(mesh: &Mesh) -> Vec<i32> {
    let (run, arc) = columns();
    let cols = 2 * run + arc;
    let bands = (PURE / BAND) as i32;
    (0..mesh.face_count())
        .map(|f| {
            let j = (f / 2) % cols;
            if j < PURE {
                (j / BAND) as i32
            } else if j >= cols - PURE {
                bands + ((j - (cols - PURE)) / BAND) as i32
            } else {
                2 * bands
            }
        })
        .collect()
}

/// The refinement's measured sigma (before the tessellation floor), in units of H.
fn measured_sigma(mesh: &Mesh, labels: &[i32]) -> f64 {
    let topology = Topology::build(mesh);
    let options = CurvatureOptions { rings: 2, normal_weighting: NormalWeighting::Max };
    let curvature = curvature::compute(mesh, &topology, &options).expect("curvature");
    let refine = RefineOptions::default();
    let refined = refine_labels(mesh, &topology, &curvature, 2, labels, &refine).expect("refine");
    refined.noise.measured / H
}

const SEEDS: std::ops::RangeInclusive<u64> = 1..=4;

#[test]
fn a_mixed_region_holding_most_vertices_does_not_set_the_noise() {
    // Without the breakdown check the count-weighted median is the mixed region's misfit
    // (seed 1: 0.210 at true 0.05; with it 0.045, 0.044, 0.048, 0.046 over the seeds, the
    // white sigma of 155-vertex bands being a little low: the smaller of two estimates).
    let noise = 0.05;
    for seed in SEEDS {
        let mesh = l_part(noise, seed);
        let labels = mixed_proposal(&mesh);
        let mixed = labels.iter().filter(|&&l| l == 2 * (PURE / BAND) as i32).count();
        assert!(2 * mixed > labels.len(), "the mixed region must hold most faces");
        let sigma = measured_sigma(&mesh, &labels);
        assert!((sigma / noise - 1.0).abs() < 0.15, "seed {seed}: measured {sigma}, true {noise}");
    }
}

#[test]
fn one_primitive_regions_keep_the_count_weighted_noise() {
    // The proposal of the true parts (plane, fillet, plane): every region measures the noise
    // and none is an outlier (0.145, 0.136, 0.148, 0.152 before and after the check).
    let noise = 0.15;
    let (run, arc) = columns();
    let cols = 2 * run + arc;
    for seed in SEEDS {
        let mesh = l_part(noise, seed);
        let labels: Vec<i32> = (0..mesh.face_count())
            .map(|f| {
                let j = (f / 2) % cols;
                i32::from(j >= run) + i32::from(j >= run + arc)
            })
            .collect();
        let sigma = measured_sigma(&mesh, &labels);
        assert!((sigma / noise - 1.0).abs() < 0.15, "seed {seed}: measured {sigma}, true {noise}");
    }
}
