//! The boundary step of the fit-verified refinement (`refine::boundary`) on noisy
//! plane-fillet-plane blends built in code, whose proposed fillet region bleeds whole face
//! columns into the tangent planes: the refined borders must come back to the true ones, the
//! same whatever the thread count.

mod common;

use common::segmentation::{grid, worst_purity};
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
    (std::f64::consts::FRAC_PI_2 * radius / H).round() as usize
}

/// A plane, a tangent quarter-cylinder fillet of `radius` and a second plane, extruded along
/// y, with vertices moved along the normal by Gaussian noise of `noise` mean edges (a fixed
/// pseudo-random sequence). Returns the mesh and the true part (0, 1 = fillet, 2) per face.
fn blend(radius: f64, noise: f64) -> (Mesh, Vec<i32>) {
    let arc = arc_columns(radius);
    let run = (FLAT / H) as usize;
    let cols = 2 * run + arc;
    let profile = |j: usize| -> (f64, f64, [f64; 2]) {
        if j <= run {
            (-FLAT + H * j as f64, 0.0, [0.0, 1.0])
        } else if j <= run + arc {
            let t = std::f64::consts::FRAC_PI_2 * (j - run) as f64 / arc as f64;
            (radius * t.sin(), -radius + radius * t.cos(), [t.sin(), t.cos()])
        } else {
            (radius, -radius - H * (j - run - arc) as f64, [1.0, 0.0])
        }
    };
    let mut gauss = normal_sequence(12345);
    let mut points = vec![[0.0; 3]; (ROWS + 1) * (cols + 1)];
    for i in 0..=ROWS {
        for j in 0..=cols {
            let (x, z, n) = profile(j);
            let d = noise * H * gauss();
            points[i * (cols + 1) + j] = [x + d * n[0], H * i as f64, z + d * n[1]];
        }
    }
    let mesh = grid(ROWS, cols, |i, j| points[i * (cols + 1) + j]);
    let part = |j: usize| i32::from(j >= run) + i32::from(j >= run + arc);
    let truth = (0..mesh.face_count()).map(|f| part((f / 2) % cols)).collect();
    (mesh, truth)
}

/// Standard normal draws (Box-Muller over a 64-bit LCG).
fn normal_sequence(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        let mut uniform = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (u, v) = (uniform(), uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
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

fn purity_after(radius: f64, noise: f64, bleed: usize) -> (f64, f64) {
    let (mesh, truth) = blend(radius, noise);
    let proposed = bleeding_proposal(&mesh, radius, bleed);
    (worst_purity(&proposed, &truth), worst_purity(&refine(&mesh, &proposed), &truth))
}

// The single-face moves used before (iterated conditional modes) left all three cases as
// proposed (worst purity 0.903, 0.713 and 0.718 after): each face of a bleeding column is
// within the noise of both primitives, so no face moves alone.

#[test]
fn one_bleeding_column_of_a_large_fillet_goes_back_at_low_noise() {
    let (before, after) = purity_after(6.0, 0.05, 1);
    assert!(before < 0.95, "proposal purity {before}");
    assert!(after >= 0.95, "worst purity {before} -> {after}");
}

#[test]
fn narrow_fillet_five_faces_wide_gets_its_border_back_at_high_noise() {
    let (before, after) = purity_after(1.5, 0.15, 1);
    assert!(before < 0.8, "proposal purity {before}");
    assert!(after >= 0.95, "worst purity {before} -> {after}");
}

#[test]
fn two_bleeding_columns_move_back_together() {
    let (before, after) = purity_after(3.0, 0.15, 2);
    assert!(before < 0.8, "proposal purity {before}");
    assert!(after >= 0.95, "worst purity {before} -> {after}");
}

#[test]
fn boundary_labels_do_not_depend_on_the_thread_count() {
    let (mesh, _) = blend(3.0, 0.15);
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
    let (mut mesh, _) = blend(radius, 0.02);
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
