//! The refinement's split and dissolution on built noisy meshes where the histogram
//! segmentation's regions mix primitives: a band along a shallow crease proposed as a region
//! of its own (half of it on each facet), which a cylinder fits within the noise, so the fit
//! test passes it; and a true narrow chamfer, which must stay. Plus determinism across
//! thread counts.

mod common;

use common::rng::Rng;
use common::segmentation::{grid, worst_purity};
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::normals::NormalWeighting;
use curvhist_core::refine::{refine_labels, RefineOptions, Refinement};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

const ROWS: usize = 30;
/// Columns of unit width on each side of the crease (the chamfer, if any, is between).
const SIDE: usize = 24;

/// A profile of unit steps across (x, z) extruded along y: a plane, `chamfer` columns turned
/// by `turn` degrees, then a plane turned by `2 turn` (a chamfer of half the crease angle)
/// when `chamfer > 0`, else a plane turned by `turn`. Vertices move along z by Gaussian
/// noise of `noise` edges. Returns the mesh and the facet (0, 1, 2) of every face.
fn folded(turn: f64, chamfer: usize, noise: f64, seed: u64) -> (Mesh, Vec<i32>) {
    let cols = 2 * SIDE + chamfer;
    let mut profile = vec![[0.0f64, 0.0]];
    for j in 0..cols {
        let facet = if j < SIDE {
            0
        } else if j < SIDE + chamfer {
            1
        } else {
            2
        };
        let angle = turn.to_radians() * facet as f64 * if chamfer > 0 { 1.0 } else { 0.5 };
        let [x, z] = profile[j];
        profile.push([x + angle.cos(), z + angle.sin()]);
    }
    let mut rng = Rng::new(seed);
    let mesh = grid(ROWS, cols, |i, j| {
        let [x, z] = profile[j];
        [x, i as f64, z + noise * rng.gaussian()]
    });
    let facet = (0..mesh.face_count())
        .map(|f| {
            let j = (f / 2) % cols;
            if j < SIDE {
                0
            } else if j < SIDE + chamfer {
                1
            } else {
                2
            }
        })
        .collect();
    (mesh, facet)
}

fn refine(mesh: &Mesh, labels: &[i32]) -> Refinement {
    let topology = Topology::build(mesh);
    let options = CurvatureOptions { rings: 2, normal_weighting: NormalWeighting::Max };
    let curvature = curvature::compute(mesh, &topology, &options).expect("curvature");
    refine_labels(mesh, &topology, &curvature, 2, labels, &RefineOptions::default())
        .expect("refinement")
}

/// Proposed labels: faces within `half_width` columns of the crease (column SIDE) are a
/// band of their own (label 1), the rest by side (0, 2).
fn band_labels(mesh: &Mesh, cols: usize, half_width: usize) -> Vec<i32> {
    (0..mesh.face_count())
        .map(|f| {
            let j = (f / 2) % cols;
            if j + half_width < SIDE {
                0
            } else if j < SIDE + half_width {
                1
            } else {
                2
            }
        })
        .collect()
}

fn region_count(labels: &[i32]) -> usize {
    let mut l = labels.to_vec();
    l.sort_unstable();
    l.dedup();
    l.len()
}

#[test]
fn a_band_along_a_shallow_crease_dissolves_into_its_facets() {
    // A 24-degree crease, the proposed band 4 columns either side of it: half the band on
    // each plane. Before the dissolution the band stayed a region (a cylinder fits it within
    // the noise): three regions, the band about 50% pure.
    let (mesh, facet) = folded(24.0, 0, 0.15, 3);
    let labels = band_labels(&mesh, 2 * SIDE, 4);
    let refined = refine(&mesh, &labels);
    assert_eq!(region_count(&refined.labels), 2, "kinds {:?}", refined.kinds);
    let purity = worst_purity(&refined.labels, &facet);
    assert!(purity >= 0.95, "worst region {purity:.3} pure");
}

#[test]
fn a_true_narrow_chamfer_stays_a_region() {
    // A chamfer 4 columns wide turned by 30 degrees between planes at 0 and 60 degrees,
    // proposed exactly: its vertices lie up to ~1 edge off both neighbouring planes (about
    // 7 sigmas), so it must not dissolve.
    let (mesh, facet) = folded(30.0, 4, 0.15, 5);
    let refined = refine(&mesh, &facet);
    assert_eq!(region_count(&refined.labels), 3, "kinds {:?}", refined.kinds);
    let purity = worst_purity(&refined.labels, &facet);
    assert!(purity >= 0.9, "worst region {purity:.3} pure");
}

#[test]
fn the_dissolution_does_not_depend_on_the_thread_count() {
    let (mesh, _) = folded(24.0, 0, 0.15, 9);
    let labels = band_labels(&mesh, 2 * SIDE, 4);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| refine(&mesh, &labels).labels)
    };
    let once = run(1);
    assert_eq!(once, run(2));
    assert_eq!(once, run(4));
}
