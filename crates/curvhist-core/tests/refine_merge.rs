//! The refinement's merge on regions larger than the union test's sample
//! (`refine::union::test_sample_size`, 7,640 vertices at the default level): the test on the
//! bounded sample agrees with the test on every vertex, a noisy cylinder cut into strips
//! becomes one cylinder per copy, and the labels do not depend on the thread count (the
//! merge tests pairs ahead in parallel).

mod common;

use common::rng::Rng;
use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::fitting::{PrimitiveType, Shape};
use curvhist_core::normals::{self, NormalWeighting};
use curvhist_core::refine::union::{fit_points, sample_points, test_union_within, tilt_of};
use curvhist_core::refine::verify::{normal_quantile, NoiseModel};
use curvhist_core::refine::{refine_labels, Context, RefineOptions};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

const RADIUS: f64 = 10.0;

/// `copies` open cylinders of radius 10 (a full turn of `around` columns, `along` rows of
/// edge ~1), side by side 30 apart, each vertex moved along the normal by Gaussian noise of
/// `sigma` (fixed seed); the radius of the columns `j >= around / 2` of each copy is
/// `RADIUS + step`.
fn cylinders(copies: usize, around: usize, along: usize, sigma: f64, step: f64) -> Mesh {
    let mut rng = Rng::new(7);
    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    for c in 0..copies {
        let base = vertices.len() as u32;
        for i in 0..=along {
            for j in 0..=around {
                let t = std::f64::consts::TAU * j as f64 / around as f64;
                let r = RADIUS + if j >= around / 2 { step } else { 0.0 } + sigma * rng.gaussian();
                vertices.push([30.0 * c as f64 + r * t.cos(), r * t.sin(), i as f64]);
            }
        }
        let id = |i: usize, j: usize| base + (i * (around + 1) + j) as u32;
        for i in 0..along {
            for j in 0..around {
                faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    Mesh::new(vertices, faces).expect("valid cylinders")
}

/// Label of every face: its copy times `strips` plus its strip of columns.
fn strip_labels(mesh: &Mesh, copies: usize, around: usize, strips: usize) -> Vec<i32> {
    let per_copy = mesh.face_count() / copies;
    (0..mesh.face_count())
        .map(|f| {
            let column = (f % per_copy / 2) % around;
            ((f / per_copy) * strips + column * strips / around) as i32
        })
        .collect()
}

fn noise(sigma: f64) -> NoiseModel {
    let z = normal_quantile(RefineOptions::default().test_level);
    NoiseModel { sigma, measured: sigma, floor: 0.0, spread: 0.05, z }
}

/// Test the union of the two halves (columns below and above `around / 2`) of one cylinder
/// of 30,000 vertices, on at most `limit` vertices of each half: `Some(ratio)` if it passes.
fn half_cylinder_union(step: f64, limit: usize) -> Option<f64> {
    let (around, along, sigma) = (200, 150, 0.02);
    let mesh = cylinders(1, around, along, sigma, step);
    let topology = Topology::build(&mesh);
    let face_normals = normals::face_normals(&mesh);
    let options = RefineOptions::default();
    let ctx = Context {
        mesh: &mesh,
        topology: &topology,
        face_normals: &face_normals,
        options: &options,
    };
    let labels = strip_labels(&mesh, 1, around, 2);
    let noise = noise(sigma);
    let half = |label: i32, radius: f64| {
        let faces: Vec<u32> =
            (0..mesh.face_count() as u32).filter(|&f| labels[f as usize] == label).collect();
        let start = Shape::Cylinder { axis: [0.0, 0.0, 1.0], point: [0.0, 0.0, 0.0], radius };
        let vertices = ctx.vertices_of(&faces);
        let shape = fit_points(&ctx, &[start], &sample_points(&ctx, &vertices, options.fit_points));
        let region = ctx.region(faces, shape);
        let tilt = tilt_of(&ctx, &region.shape.expect("fitted"), &region.faces, limit, &noise);
        (region, tilt)
    };
    let (a, b) = (half(0, RADIUS), half(1, RADIUS + step));
    assert!(a.0.vertices.len() > 10_000 && b.0.vertices.len() > 10_000);
    test_union_within(&ctx, &noise, (&a.0, a.1), (&b.0, b.1), limit).map(|u| u.ratio)
}

#[test]
fn union_test_on_the_bounded_sample_agrees_with_the_full_test() {
    let sample = curvhist_core::refine::union::test_sample_size(&noise(1.0));
    // One cylinder: both pass, with nearly the same statistic (the sample's ratio is an
    // estimate of the full one within a few times its resolution z sqrt(2 / n)).
    let full = half_cylinder_union(0.0, usize::MAX).expect("one cylinder passes in full");
    let sampled = half_cylinder_union(0.0, sample).expect("one cylinder passes on the sample");
    assert!((full - sampled).abs() < 0.1, "full {full}, sampled {sampled}");
    // Halves 5 sigma apart in radius: two cylinders, refused either way.
    assert_eq!(half_cylinder_union(0.1, usize::MAX), None);
    assert_eq!(half_cylinder_union(0.1, sample), None);
}

fn refine_strips(mesh: &Mesh, labels: &[i32]) -> curvhist_core::refine::Refinement {
    let topology = Topology::build(mesh);
    let options = CurvatureOptions { rings: 2, normal_weighting: NormalWeighting::Max };
    let curvature = curvature::compute(mesh, &topology, &options).expect("curvature");
    let refine = RefineOptions { split: false, boundary: false, ..RefineOptions::default() };
    refine_labels(mesh, &topology, &curvature, 2, labels, &refine).expect("refinement")
}

#[test]
fn strips_of_large_cylinders_merge_to_one_per_copy_whatever_the_thread_count() {
    // 3 copies of 12,000 vertices, 6 strips each: the unions outgrow the test sample, and
    // strips of different copies are disjoint pairs the merge tests ahead in parallel.
    let (copies, around, along, strips) = (3, 120, 99, 6);
    let mesh = cylinders(copies, around, along, 0.02, 0.0);
    let labels = strip_labels(&mesh, copies, around, strips);
    let runs: Vec<curvhist_core::refine::Refinement> = [1, 2, 3]
        .iter()
        .map(|&threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| refine_strips(&mesh, &labels))
        })
        .collect();
    assert_eq!(runs[0].kinds, vec![PrimitiveType::Cylinder; copies]);
    assert_eq!(runs[0].merges, copies * (strips - 1));
    for run in &runs[1..] {
        assert_eq!(run.labels, runs[0].labels);
        assert_eq!(run.fit_ratios, runs[0].fit_ratios);
    }
}

/// A band of a torus (major radius 13, tube 0.25, as the fandisk's fillet) over `arc` radians
/// of its ring in `segments` columns and two rows of triangles across 45 degrees of the tube:
/// three circles of vertices. Faces of row 0 come first.
fn torus_band(segments: usize, arc: f64) -> Mesh {
    let (major, minor) = (13.0, 0.25);
    let mut vertices = Vec::new();
    for i in 0..3 {
        let phi = (i as f64 - 1.0) * 22.5f64.to_radians();
        for j in 0..=segments {
            let theta = arc * j as f64 / segments as f64;
            let rho = major + minor * phi.cos();
            vertices.push([rho * theta.cos(), rho * theta.sin(), minor * phi.sin()]);
        }
    }
    let id = |i: usize, j: usize| (i * (segments + 1) + j) as u32;
    let mut faces = Vec::new();
    for i in 0..2 {
        for j in 0..segments {
            faces.push([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i + 1, j)]);
        }
    }
    Mesh::new(vertices, faces).expect("valid band")
}

#[test]
fn two_halves_of_a_torus_fitted_as_sphere_and_cone_merge_into_the_torus() {
    use curvhist_core::fitting::{init_cone, init_sphere};
    use curvhist_core::refine::union::test_union_joint;
    let segments = 23;
    let mesh = torus_band(segments, 0.18);
    let topology = Topology::build(&mesh);
    let face_normals = normals::face_normals(&mesh);
    let options = RefineOptions::default();
    let ctx = Context {
        mesh: &mesh,
        topology: &topology,
        face_normals: &face_normals,
        options: &options,
    };
    let noise = noise(0.02 * topology.mean_edge_length);
    let row = |r: u32| -> Vec<u32> {
        (0..2 * segments as u32).map(|f| f + r * 2 * segments as u32).collect()
    };
    let part = |faces: Vec<u32>, sphere: bool| {
        let vertices = ctx.vertices_of(&faces);
        let points = sample_points(&ctx, &vertices, options.fit_points);
        let start = if sphere {
            init_sphere(&points)
        } else {
            let centroids: Vec<_> = faces
                .iter()
                .map(|&f| {
                    let [a, b, c] = mesh.faces()[f as usize].map(|v| mesh.vertices()[v as usize]);
                    [
                        (a[0] + b[0] + c[0]) / 3.0,
                        (a[1] + b[1] + c[1]) / 3.0,
                        (a[2] + b[2] + c[2]) / 3.0,
                    ]
                })
                .collect();
            let normals: Vec<_> = faces.iter().map(|&f| face_normals[f as usize]).collect();
            init_cone(&centroids, &normals)
        };
        let shape = fit_points(&ctx, &[start.expect("a start")], &points);
        let region = ctx.region(faces, shape);
        let tilt = tilt_of(&ctx, &region.shape.expect("fitted"), &region.faces, usize::MAX, &noise);
        (region, tilt)
    };
    let (a, b) = (part(row(0), true), part(row(1), false));
    assert_eq!(a.0.shape.map(|s| s.kind()), Some(PrimitiveType::Sphere));
    assert_eq!(b.0.shape.map(|s| s.kind()), Some(PrimitiveType::Cone));
    let limit = usize::MAX;
    let union = test_union_joint(&ctx, &noise, (&a.0, a.1), (&b.0, b.1), limit)
        .expect("the two halves are one torus");
    let Shape::Torus { major_radius, minor_radius, .. } = union.shape else {
        panic!("a torus, got {:?}", union.shape);
    };
    assert!(
        // over 10 degrees of the ring its radius is the weakly determined parameter
        (major_radius / 13.0 - 1.0).abs() < 0.05 && (minor_radius / 0.25 - 1.0).abs() < 0.02,
        "torus {major_radius} / {minor_radius}"
    );
}

#[test]
fn only_a_sphere_with_a_cylinder_or_cone_has_a_joint_type() {
    use curvhist_core::refine::union::joint_type;
    use PrimitiveType::{Cone, Cylinder, Plane, Sphere, Torus};
    assert_eq!(joint_type(Sphere, Cone), Some(Torus));
    assert_eq!(joint_type(Cylinder, Sphere), Some(Torus));
    // A plane and a fillet (cylinder or torus) are fitted as the fillet's type only: the
    // third-type fit of such unions merged planar facets and a 12-face fillet into a cone.
    for (a, b) in
        [(Plane, Cylinder), (Plane, Torus), (Cylinder, Cone), (Plane, Cone), (Sphere, Torus)]
    {
        assert_eq!(joint_type(a, b), None, "{a:?} + {b:?}");
    }
}
