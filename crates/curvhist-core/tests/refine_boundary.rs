//! The boundary step of the fit-verified refinement (`refine::boundary`) on noisy
//! plane-fillet-plane blends built in code, whose proposed fillet region bleeds whole face
//! columns into the tangent planes: the refined borders must come back to the true ones up to
//! the band where both primitives explain the faces within the noise, over several noise
//! draws, the same whatever the thread count.

mod common;

use common::segmentation::{grid, worst_purity, Blend};
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::normals::NormalWeighting;
use curvhist_core::refine::{refine_labels, RefineOptions};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

/// Face size and rows of the blends.
const H: f64 = 0.5;
const ROWS: usize = 30;
const FLAT: f64 = 8.0;

/// Columns of the fillet (an arc of a quarter turn at radius `radius`).
fn arc_columns(radius: f64) -> usize {
    Blend { h: H, flat: FLAT, radius }.arc()
}

/// A plane, a tangent quarter-cylinder fillet of `radius` and a second plane, extruded along
/// y, with vertices moved along the normal by Gaussian noise of `noise` mean edges (a fixed
/// pseudo-random sequence). Returns the mesh and the true part (0, 1 = fillet, 2) per face.
fn blend(radius: f64, noise: f64, seed: u64) -> (Mesh, Vec<i32>) {
    let blend = Blend { h: H, flat: FLAT, radius };
    let (run, arc, cols) = (blend.run(), blend.arc(), blend.columns());
    let mesh = blend.mesh(ROWS, noise, seed);
    let part = |j: usize| i32::from(j >= run) + i32::from(j >= run + arc);
    let truth = (0..mesh.face_count()).map(|f| part((f / 2) % cols)).collect();
    (mesh, truth)
}

/// The proposal: the fillet region reaches `bleed` face columns into each plane.
fn bleeding_proposal(mesh: &Mesh, radius: f64, bleed: usize) -> Vec<i32> {
    let (run, arc) = ((FLAT / H) as usize, arc_columns(radius));
    let cols = 2 * run + arc;
    (0..mesh.face_count())
        .map(|f| {
            let j = (f / 2) % cols;
            i32::from(j + bleed >= run) + i32::from(j >= run + arc + bleed)
        })
        .collect()
}

fn refine(mesh: &Mesh, labels: &[i32]) -> Vec<i32> {
    let topology = Topology::build(mesh);
    let options = CurvatureOptions { rings: 2, normal_weighting: NormalWeighting::Max };
    let curvature = curvature::compute(mesh, &topology, &options).expect("curvature");
    let refine = RefineOptions { split: false, merge: false, ..RefineOptions::default() };
    refine_labels(mesh, &topology, &curvature, 2, labels, &refine).expect("refinement").labels
}

/// Draws of the noise each bound is asserted over (no lucky seed).
const SEEDS: std::ops::RangeInclusive<u64> = 1..=8;

/// Half-width (arc length, from a tangent line) of the band where the plane and the fillet of
/// `radius` are within `3 sigma` of each other: there `x^2 / (2 radius) < 3 sigma`, so a face
/// is explained by both primitives within the noise and may go either way.
fn ambiguous_width(radius: f64, noise: f64) -> f64 {
    (6.0 * radius * noise * H).sqrt()
}

/// Faces of `labels` off their true part, all of them and those whose column centre lies
/// beyond the ambiguous band of the tangent lines ([`ambiguous_width`]).
fn misassigned(labels: &[i32], truth: &[i32], radius: f64, noise: f64) -> (usize, usize) {
    let (run, arc) = ((FLAT / H) as usize, arc_columns(radius));
    let cols = 2 * run + arc;
    let from_tangent = |j: usize| {
        let centre = j as f64 + 0.5;
        (centre - run as f64).abs().min((centre - (run + arc) as f64).abs()) * H
    };
    let wrong: Vec<usize> = (0..truth.len()).filter(|&f| labels[f] != truth[f]).collect();
    let far =
        wrong.iter().filter(|&&f| from_tangent((f / 2) % cols) >= ambiguous_width(radius, noise));
    (wrong.len(), far.count())
}

/// Per draw: (proposal's worst purity, refined worst purity, far faces misassigned by the
/// proposal, far faces misassigned after).
fn refine_draws(radius: f64, noise: f64, bleed: usize) -> Vec<(f64, f64, usize, usize)> {
    SEEDS
        .map(|seed| {
            let (mesh, truth) = blend(radius, noise, seed);
            let proposed = bleeding_proposal(&mesh, radius, bleed);
            let refined = refine(&mesh, &proposed);
            let (_, far_before) = misassigned(&proposed, &truth, radius, noise);
            let (_, far_after) = misassigned(&refined, &truth, radius, noise);
            (worst_purity(&proposed, &truth), worst_purity(&refined, &truth), far_before, far_after)
        })
        .collect()
}

// The bounds hold over every draw of SEEDS. Faces inside the ambiguous band are within the
// noise of both primitives (the first column beside the tangent line of the r = 6 fillet at
// noise 0.05 is 0.2 sigma from both): they go either way from draw to draw, so no purity
// bound of the whole region holds there (asserted at one noise draw, "one bleeding column
// goes back to purity 0.95" held for 5 of 8 draws). The single-face moves used before
// (iterated conditional modes) left these proposals as they were: each face of a bleeding
// column is within the noise of both primitives, so no face moves alone.

#[test]
fn bleed_beyond_the_noise_of_a_large_fillet_goes_back_at_low_noise() {
    for (before, after, far_before, far_after) in refine_draws(6.0, 0.05, 3) {
        assert!(far_before > 0 && before < 0.9, "proposal purity {before}");
        assert_eq!(far_after, 0, "worst purity {before} -> {after}");
        assert!(after > before, "worst purity {before} -> {after}");
    }
}

#[test]
fn narrow_fillet_five_faces_wide_gets_its_border_back_at_high_noise() {
    // Both bleeding columns lie inside the ambiguous band (1.6 columns wide here): the bound is
    // that no face beyond it ends up misassigned, and the region is purer than proposed.
    for (before, after, _, far_after) in refine_draws(1.5, 0.15, 2) {
        assert!(before < 0.8, "proposal purity {before}");
        assert_eq!(far_after, 0, "worst purity {before} -> {after}");
        assert!(after > before, "worst purity {before} -> {after}");
    }
}

#[test]
fn bleeding_columns_move_back_together() {
    // A column beyond the band moves back whole: of its 2 x ROWS faces, a face may stay on a
    // noise spike (3-5 faces in 2 of 12 draws measured), never the column.
    for (before, after, far_before, far_after) in refine_draws(3.0, 0.15, 3) {
        assert!(far_before >= 2 * ROWS && before < 0.8, "proposal purity {before}");
        assert!(far_after < 2 * ROWS, "{far_after} far faces left; purity {before} -> {after}");
        assert!(after > before, "worst purity {before} -> {after}");
    }
}

#[test]
fn boundary_labels_do_not_depend_on_the_thread_count() {
    let (mesh, _) = blend(3.0, 0.15, 1);
    let proposed = bleeding_proposal(&mesh, 3.0, 2);
    let runs: Vec<Vec<i32>> = [1, 2]
        .iter()
        .map(|&threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| refine(&mesh, &proposed))
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn faces_no_primitive_explains_keep_their_label() {
    let radius = 3.0;
    let (mut mesh, _) = blend(radius, 0.02, 1);
    let (run, arc) = ((FLAT / H) as usize, arc_columns(radius));
    let cols = 2 * run + arc;
    let raised = [15 * (cols + 1) + run + 1];
    let mut points: Vec<[f64; 3]> = mesh.vertices().to_vec();
    for &v in &raised {
        points[v][2] += H;
    }
    mesh = grid(ROWS, cols, |i, j| points[i * (cols + 1) + j]);
    // A bump on the fillet next to plane 0 (the faces around one vertex lifted by a face
    // size): neither the plane nor the fillet explains its faces. The proposal gives it to
    // plane 0, though the fillet borders it on more edges: only the Potts term favours the
    // fillet, no data does. (Without the explained-move rule one of its faces moves.)
    let mut proposed = bleeding_proposal(&mesh, radius, 0);
    let bump: Vec<usize> = (0..mesh.face_count())
        .filter(|&f| mesh.faces()[f].iter().any(|v| raised.contains(&(*v as usize))))
        .collect();
    for &f in &bump {
        proposed[f] = 0;
    }
    let refined = refine(&mesh, &proposed);
    let moved = bump.iter().filter(|&&f| refined[f] != refined[bump[0]]).count();
    assert_eq!(moved, 0, "the bump was split");
    let plane = refined[(10 * cols) * 2];
    assert_eq!(refined[bump[0]], plane, "the bump left the plane's region");
}

#[test]
fn failing_fillet_region_gives_its_bleed_back() {
    // Three columns of each plane in a fillet five columns wide: the region fails its fit
    // test, robust form included, so the expansion moves never touch it; only the verified
    // release (its faces leave to the planes that explain them, kept since the remaining
    // fillet then passes) gives the bleed back. Without the release every draw stays as
    // proposed (purity 0.455).
    for (before, after, far_before, far_after) in refine_draws(1.5, 0.05, 3) {
        assert!(far_before > 0 && before < 0.5, "proposal purity {before}");
        assert_eq!(far_after, 0, "worst purity {before} -> {after}");
        assert!(after > before, "worst purity {before} -> {after}");
    }
}
