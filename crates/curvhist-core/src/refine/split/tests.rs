//! Tests of the split on built meshes.

use super::*;
use crate::fitting::Shape;
use crate::normals::face_normals;
use crate::vec3::{add, normalized, scale};

/// Deterministic standard normal samples (splitmix64 + Box-Muller).
struct Gaussian(u64);

impl Gaussian {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
    }
}

/// A grid surface `surface(u, v) -> (point, unit normal)` over `nu x nv` unit steps, each
/// vertex moved along its normal by Gaussian noise of `noise` (mesh edges are ~1).
/// Returns the mesh and the (u, v) centre of every face.
fn grid_mesh(
    nu: usize,
    nv: usize,
    noise: f64,
    seed: u64,
    surface: impl Fn(f64, f64) -> (Vec3, Vec3),
) -> (Mesh, Vec<[f64; 2]>) {
    let mut rng = Gaussian(seed);
    let mut vertices = Vec::new();
    for j in 0..=nv {
        for i in 0..=nu {
            let (p, n) = surface(i as f64, j as f64);
            vertices.push(add(p, scale(n, noise * rng.sample())));
        }
    }
    let index = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut faces = Vec::new();
    let mut centres = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j + 1));
            faces.push([a, b, c]);
            faces.push([a, c, d]);
            centres.push([i as f64 + 2.0 / 3.0, j as f64 + 1.0 / 3.0]);
            centres.push([i as f64 + 1.0 / 3.0, j as f64 + 2.0 / 3.0]);
        }
    }
    (Mesh::new(vertices, faces).expect("valid grid mesh"), centres)
}

/// The split of `faces` of `mesh` at a noise of `noise` edge lengths (NaN: noise unknown).
fn split_faces(mesh: &Mesh, noise: f64, faces: &[u32]) -> Vec<Vec<u32>> {
    let topology = Topology::build(mesh);
    let normals = face_normals(mesh);
    let ctx = SplitContext {
        mesh,
        topology: &topology,
        face_normals: &normals,
        noise_sigma: noise * topology.mean_edge_length,
        mean_edge: topology.mean_edge_length,
    };
    split_region(&ctx, faces)
}

fn split_all(mesh: &Mesh, noise: f64) -> Vec<Vec<u32>> {
    let faces: Vec<u32> = (0..mesh.face_count() as u32).collect();
    split_faces(mesh, noise, &faces)
}

/// Plane z = 0 for u < PLANE, then a concave quarter-cylinder fillet of radius FILLET
/// tangent to it (u is arc length), extruded along y.
const PLANE: f64 = 20.0;
const FILLET: f64 = 8.0;

fn fillet(noise: f64, seed: u64) -> (Mesh, Vec<[f64; 2]>) {
    let arc = (FILLET * std::f64::consts::FRAC_PI_2).round() as usize;
    grid_mesh(PLANE as usize + arc, 24, noise, seed, |u, v| {
        let s = u - PLANE;
        if s <= 0.0 {
            ([s, v, 0.0], [0.0, 0.0, 1.0])
        } else {
            let t = s / FILLET;
            ([FILLET * t.sin(), v, FILLET * (1.0 - t.cos())], [-t.sin(), 0.0, t.cos()])
        }
    })
}

#[test]
fn plane_and_tangent_fillet_split_at_the_true_boundary() {
    let (mesh, centres) = fillet(0.15, 7);
    let parts = split_all(&mesh, 0.15);
    assert_eq!(
        parts.len(),
        2,
        "parts of sizes {:?}",
        parts.iter().map(Vec::len).collect::<Vec<_>>()
    );
    // Name each part by the side of the boundary most of its faces lie on.
    let on_plane = |f: u32| centres[f as usize][0] < PLANE;
    let mut misplaced: Vec<u32> = Vec::new();
    for part in &parts {
        let plane_side = part.iter().filter(|&&f| on_plane(f)).count() * 2 > part.len();
        misplaced.extend(part.iter().filter(|&&f| on_plane(f) != plane_side));
    }
    // Within two columns of faces of the tangent line, and at most two columns' worth.
    let worst =
        misplaced.iter().map(|&f| (centres[f as usize][0] - PLANE).abs()).fold(0.0, f64::max);
    assert!(worst < 2.0, "a face {worst:.2} edges from the boundary is misplaced");
    assert!(misplaced.len() <= 2 * 2 * 24, "{} faces misplaced", misplaced.len());
}

#[test]
fn a_noisy_cylinder_is_not_split() {
    let radius = 8.0;
    let (mesh, _) = grid_mesh(25, 24, 0.15, 11, |u, v| {
        let t = u / radius;
        ([radius * t.cos(), radius * t.sin(), v], [t.cos(), t.sin(), 0.0])
    });
    let parts = split_all(&mesh, 0.15);
    assert!(parts.len() <= 1, "split into {} parts", parts.len());
    if let Some(part) = parts.first() {
        assert_eq!(part.len(), mesh.face_count());
    }
}

#[test]
fn a_free_form_bump_is_left_whole() {
    // Two anisotropic Gaussian bumps: no primitive explains the whole, small ones would.
    let height = |x: f64, y: f64| {
        4.0 * (-((x - 12.0).powi(2) / 50.0 + (y - 12.0).powi(2) / 18.0)).exp()
            + 2.5 * (-((x - 26.0).powi(2) + (y - 18.0).powi(2)) / 32.0).exp()
    };
    let (mesh, _) = grid_mesh(40, 30, 0.15, 13, |x, y| {
        let h = 1e-5;
        let gx = (height(x + h, y) - height(x - h, y)) / (2.0 * h);
        let gy = (height(x, y + h) - height(x, y - h)) / (2.0 * h);
        let n = normalized([-gx, -gy, 1.0]).unwrap();
        ([x, y, height(x, y)], n)
    });
    let parts = split_all(&mesh, 0.15);
    assert!(parts.is_empty(), "free-form split into {} parts", parts.len());
}

#[test]
fn the_split_is_deterministic() {
    let (mesh, _) = fillet(0.15, 21);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| split_all(&mesh, 0.15))
    };
    let once = run(1);
    assert!(!once.is_empty());
    assert_eq!(once, run(3));
    // The order of the input faces does not matter either.
    let reversed: Vec<u32> = (0..mesh.face_count() as u32).rev().collect();
    assert_eq!(once, split_faces(&mesh, 0.15, &reversed));
}

#[test]
fn bad_input_gives_no_split() {
    let (mesh, _) = fillet(0.0, 1);
    assert!(split_faces(&mesh, f64::NAN, &[]).is_empty());
    assert!(split_faces(&mesh, f64::NAN, &[0, 1, u32::MAX]).is_empty());
    assert!(split_faces(&mesh, f64::NAN, &[0, 1, 2]).is_empty());
}

/// A plane (z = 0, u < FOLD), a narrow 45-degree chamfer CHAMFER edges wide, and a vertical
/// wall, as a grid over the unfolded profile (u is arc length). Returns the mesh and, per face,
/// the facet it lies on (0, 1, 2).
const FOLD: f64 = 20.0;
const CHAMFER: f64 = 3.0;

fn chamfered_fold(noise: f64, seed: u64) -> (Mesh, Vec<usize>) {
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let (mesh, centres) =
        grid_mesh(2 * FOLD as usize + CHAMFER as usize, 24, noise, seed, |u, v| {
            let s = u - FOLD;
            let t = s - CHAMFER;
            if s <= 0.0 {
                ([u, v, 0.0], [0.0, 0.0, 1.0])
            } else if t <= 0.0 {
                ([FOLD + r * s, v, r * s], [-r, 0.0, r])
            } else {
                let edge = [FOLD + r * CHAMFER, v, r * CHAMFER];
                ([edge[0], v, edge[2] + t], [-1.0, 0.0, 0.0])
            }
        });
    let facet = centres
        .iter()
        .map(|c| usize::from(c[0] > FOLD) + usize::from(c[0] > FOLD + CHAMFER))
        .collect();
    (mesh, facet)
}

#[test]
fn a_noisy_chamfered_fold_splits_into_its_facets() {
    // At noise 0.15 the tilt tolerance (3.5 tilt sigmas, about 44 degrees) lets a fit grow
    // across the 45-degree creases: one part bridging plane, chamfer and wall has structured
    // residuals and must not be taken.
    let (mesh, facet) = chamfered_fold(0.15, 5);
    let parts = split_all(&mesh, 0.15);
    assert!(parts.len() >= 2, "split into {} parts", parts.len());
    for side in [0, 2] {
        let faces = facet.iter().filter(|&&f| f == side).count();
        let best = parts
            .iter()
            .map(|p| p.iter().filter(|&&f| facet[f as usize] == side).count())
            .max()
            .unwrap_or(0);
        let purity = |p: &Vec<u32>| {
            p.iter().filter(|&&f| facet[f as usize] == side).count() as f64 / p.len() as f64
        };
        let home = parts
            .iter()
            .max_by_key(|p| p.iter().filter(|&&f| facet[f as usize] == side).count())
            .unwrap();
        assert!(best * 10 >= 9 * faces, "facet {side}: only {best} of {faces} faces in one part");
        assert!(purity(home) >= 0.9, "facet {side}'s part is {:.2} pure", purity(home));
    }
}

#[test]
fn a_horn_torus_fit_is_plausible_a_spindle_is_not() {
    // The corner of two fillets of one radius is a horn torus (tube = ring radius); noisy fits
    // land on either side of equality. A tube wider than its ring by more than the noise's
    // distance tolerance is a spindle, which a sphere explains more simply.
    let noise = Noise::new(0.15, 1.0);
    let torus = |major_radius: f64, minor_radius: f64| Shape::Torus {
        center: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        major_radius,
        minor_radius,
    };
    let slack = noise.distance_tolerance;
    assert!(fit::plausible(&torus(3.75, 3.75), 20.0, slack));
    assert!(fit::plausible(&torus(3.75, 3.75 + 0.5 * slack), 20.0, slack));
    assert!(!fit::plausible(&torus(3.75, 3.75 + 2.0 * slack), 20.0, slack));
    assert!(!fit::plausible(&torus(3.75, 5.0), 20.0, slack));
}
