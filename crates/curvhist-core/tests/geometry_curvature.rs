//! Principal curvatures against analytic surfaces: values, signs, directions, invariance
//! under rigid motion, scaling and vertex order, determinism, and NaN or errors where the
//! estimate is undefined.

mod common;

use common::analytic::{
    cylinder, interior_vertices, line_angle_degrees, plane, rotated_scaled, sphere, torus,
    AnalyticMesh, Tessellation,
};
use common::rng::Rng;
use curvhist_core::curvature::{compute, principal_curvatures, Curvature, CurvatureOptions};
use curvhist_core::normals::NormalWeighting;
use curvhist_core::topology::Topology;
use curvhist_core::{Error, Mesh};

const UNIFORM: Tessellation = Tessellation::Uniform;
const IRREGULAR: Tessellation = Tessellation::Irregular { seed: 5 };

fn estimate(mesh: &Mesh) -> (Topology, Curvature) {
    let topology = Topology::build(mesh);
    let curvature = compute(mesh, &topology, &CurvatureOptions::default()).unwrap();
    (topology, curvature)
}

/// Fraction of `vertices` for which `passes` holds.
fn pass_rate(vertices: &[usize], passes: impl Fn(usize) -> bool) -> f64 {
    vertices.iter().filter(|&&v| passes(v)).count() as f64 / vertices.len() as f64
}

fn relative_error(value: f64, truth: f64, reference: f64) -> f64 {
    (value - truth).abs() / reference
}

#[test]
fn default_options_are_one_ring_and_max_normals() {
    let options = CurvatureOptions::default();
    assert_eq!((options.rings, options.normal_weighting), (1, NormalWeighting::Max));
}

#[test]
fn sphere_gives_plus_one_over_radius_everywhere() {
    for (name, surface) in
        [("icosphere", sphere(10.0, 4, UNIFORM)), ("cube sphere", sphere(10.0, 24, IRREGULAR))]
    {
        let (_, curvature) = estimate(&surface.mesh);
        assert_eq!(curvature.undefined_count, 0, "{name}");
        for v in 0..surface.mesh.vertex_count() {
            assert!(
                relative_error(curvature.kmin[v], 0.1, 0.1) < 0.02,
                "{name} kmin {}",
                curvature.kmin[v]
            );
            assert!(
                relative_error(curvature.kmax[v], 0.1, 0.1) < 0.02,
                "{name} kmax {}",
                curvature.kmax[v]
            );
            assert!(curvature.kmin[v] <= curvature.kmax[v]);
            assert!((curvature.mean[v] - 0.1).abs() < 0.002);
            assert!((curvature.gauss[v] - 0.01).abs() < 0.0004);
        }
    }
}

#[test]
fn sphere_with_inward_normals_gives_minus_one_over_radius() {
    let surface = sphere(10.0, 24, IRREGULAR);
    let flipped: Vec<[u32; 3]> = surface.mesh.faces().iter().map(|&[a, b, c]| [a, c, b]).collect();
    let (_, curvature) = estimate(&Mesh::new(surface.mesh.vertices().to_vec(), flipped).unwrap());
    assert!(curvature
        .kmin
        .iter()
        .chain(&curvature.kmax)
        .all(|&k| relative_error(k, -0.1, 0.1) < 0.02));
}

#[test]
fn plane_is_flat() {
    for surface in [plane(10.0, 20, UNIFORM), plane(10.0, 20, IRREGULAR)] {
        let (topology, curvature) = estimate(&surface.mesh);
        let mean_edge = topology.mean_edge_length;
        for v in interior_vertices(&topology, 0) {
            assert!(
                curvature.kmin[v].abs() * mean_edge < 1e-12
                    && curvature.kmax[v].abs() * mean_edge < 1e-12
            );
        }
    }
}

/// Cylinder r = 5: kmax = 1/r around, kmin = 0 along the axis, which is dmin.
fn check_cylinder(surface: &AnalyticMesh, within_5_percent: f64, axis_within_10_degrees: f64) {
    let reference = 0.2;
    let (topology, curvature) = estimate(&surface.mesh);
    let interior = interior_vertices(&topology, 1);
    let kmax_rate =
        pass_rate(&interior, |v| relative_error(curvature.kmax[v], reference, reference) < 0.05);
    let kmin_rate =
        pass_rate(&interior, |v| relative_error(curvature.kmin[v], 0.0, reference) < 0.05);
    let axis_rate =
        pass_rate(&interior, |v| line_angle_degrees(curvature.dmin[v], [0.0, 0.0, 1.0]) < 10.0);
    assert!(kmax_rate >= within_5_percent, "kmax within 5%: {kmax_rate}");
    assert!(kmin_rate >= within_5_percent, "kmin within 5% of 1/r: {kmin_rate}");
    assert!(axis_rate >= axis_within_10_degrees, "dmin within 10 degrees of the axis: {axis_rate}");
}

#[test]
fn cylinder_uniform() {
    check_cylinder(&cylinder(5.0, 30.0, 64, 40, UNIFORM), 1.0, 1.0);
}

#[test]
fn cylinder_irregular() {
    check_cylinder(&cylinder(5.0, 30.0, 96, 90, IRREGULAR), 0.9, 0.95);
}

/// Torus R = 10, r = 3: kmax = 1/r across the tube, kmin = cos(phi) / (R + r cos(phi)) along
/// the parallels; elliptic outside, hyperbolic (saddle, kmin < 0) on the inner side.
fn check_torus(surface: &AnalyticMesh, within_5_percent: f64) {
    let reference = 1.0 / 3.0;
    let (_, curvature) = estimate(&surface.mesh);
    let all: Vec<usize> = (0..surface.mesh.vertex_count()).collect();
    let rate = pass_rate(&all, |v| {
        relative_error(curvature.kmin[v], surface.kmin[v], reference) < 0.05
            && relative_error(curvature.kmax[v], surface.kmax[v], reference) < 0.05
    });
    assert!(rate >= within_5_percent, "kmin and kmax within 5% of 1/r: {rate}");
    // Where |kmin| is clearly non-zero, the sign of the Gaussian curvature must be right.
    let clear: Vec<usize> = all.iter().copied().filter(|&v| surface.kmin[v].abs() > 0.05).collect();
    let sign_rate = pass_rate(&clear, |v| (curvature.gauss[v] > 0.0) == (surface.kmin[v] > 0.0));
    assert!(sign_rate >= 0.99, "Gaussian curvature sign: {sign_rate}");
    let direction_rate = pass_rate(&clear, |v| {
        line_angle_degrees(curvature.dmin[v], surface.dmin[v].unwrap()) < 10.0
    });
    assert!(direction_rate >= 0.95, "dmin along the parallels: {direction_rate}");
}

#[test]
fn torus_uniform() {
    check_torus(&torus(10.0, 3.0, 160, 48, UNIFORM), 1.0);
}

#[test]
fn torus_irregular() {
    check_torus(&torus(10.0, 3.0, 200, 60, IRREGULAR), 0.85);
}

#[test]
fn invariant_under_rotation_and_scale() {
    let original = torus(10.0, 3.0, 80, 24, IRREGULAR);
    let factor = 3.7;
    let moved = rotated_scaled(&original, [0.3, -1.0, 0.5], 1.1, factor);
    let (_, before) = estimate(&original.mesh);
    let (_, after) = estimate(&moved.mesh);
    let tolerance = 1e-9 / 3.0;
    for v in 0..original.mesh.vertex_count() {
        assert!((after.kmin[v] * factor - before.kmin[v]).abs() < tolerance);
        assert!((after.kmax[v] * factor - before.kmax[v]).abs() < tolerance);
    }
}

#[test]
fn invariant_under_vertex_reordering() {
    let surface = torus(10.0, 3.0, 60, 20, IRREGULAR);
    let vertex_count = surface.mesh.vertex_count();
    // Fisher-Yates shuffle: new_index[old] is where vertex `old` goes.
    let mut new_index: Vec<u32> = (0..vertex_count as u32).collect();
    let mut rng = Rng::new(42);
    for i in (1..vertex_count).rev() {
        new_index.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
    let mut vertices = vec![[0.0; 3]; vertex_count];
    for (old, &p) in surface.mesh.vertices().iter().enumerate() {
        vertices[new_index[old] as usize] = p;
    }
    let faces = surface.mesh.faces().iter().map(|f| f.map(|v| new_index[v as usize])).collect();
    let (_, before) = estimate(&surface.mesh);
    let (_, after) = estimate(&Mesh::new(vertices, faces).unwrap());
    for (old, &new) in new_index.iter().enumerate() {
        let new = new as usize;
        assert!((after.kmin[new] - before.kmin[old]).abs() < 1e-12);
        assert!((after.kmax[new] - before.kmax[old]).abs() < 1e-12);
    }
}

#[test]
fn same_result_with_any_thread_count() {
    let surface = torus(10.0, 3.0, 200, 60, IRREGULAR);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let topology = Topology::build(&surface.mesh);
            let options = CurvatureOptions { rings: 2, ..CurvatureOptions::default() };
            let curvature = compute(&surface.mesh, &topology, &options).unwrap();
            (topology.mean_edge_length.to_bits(), curvature.kmin, curvature.kmax, curvature.dmin)
        })
    };
    let single = run(1);
    for threads in [2, 3, 8] {
        let (edge, kmin, kmax, dmin) = run(threads);
        assert_eq!(edge, single.0);
        assert!(kmin.iter().zip(&single.1).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(kmax.iter().zip(&single.2).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(dmin
            .iter()
            .flatten()
            .zip(single.3.iter().flatten())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn wider_rings_stay_accurate_on_a_smooth_sphere() {
    let surface = sphere(10.0, 24, IRREGULAR);
    let topology = Topology::build(&surface.mesh);
    for rings in 1..=4 {
        let options = CurvatureOptions { rings, ..CurvatureOptions::default() };
        let curvature = compute(&surface.mesh, &topology, &options).unwrap();
        assert!(
            curvature.kmax.iter().all(|&k| relative_error(k, 0.1, 0.1) < 0.02),
            "rings = {rings}"
        );
    }
}

#[test]
fn bad_arguments_are_errors() {
    let surface = sphere(1.0, 1, UNIFORM);
    let topology = Topology::build(&surface.mesh);
    let normals = &surface.normals;
    let zero_rings = principal_curvatures(&surface.mesh, &topology, normals, 0);
    assert!(matches!(zero_rings, Err(Error::InvalidParameter(_))));
    let short = principal_curvatures(&surface.mesh, &topology, &normals[1..], 1);
    assert!(matches!(short, Err(Error::LengthMismatch { what: "normals", .. })));
    let other_topology = Topology::build(&sphere(1.0, 2, UNIFORM).mesh);
    let mismatched = principal_curvatures(&surface.mesh, &other_topology, normals, 1);
    assert!(matches!(mismatched, Err(Error::LengthMismatch { .. })));
}

fn all_nan(curvature: &Curvature, v: usize) -> bool {
    [curvature.kmin[v], curvature.kmax[v], curvature.mean[v], curvature.gauss[v]]
        .iter()
        .all(|k| k.is_nan())
        && curvature.dmin[v].iter().chain(&curvature.dmax[v]).all(|c| c.is_nan())
}

#[test]
fn too_few_neighbours_or_isolated_vertex_is_nan_and_counted() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [4.0, 4.0, 4.0]];
    let (_, curvature) = estimate(&Mesh::new(vertices, vec![[0, 1, 2]]).unwrap());
    assert!((0..4).all(|v| all_nan(&curvature, v)));
    assert_eq!(curvature.undefined_count, 4);
}

#[test]
fn nearly_parallel_directions_are_nan() {
    // Vertex 0 sees its three neighbours within a fraction of a degree of the x axis.
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.002, 0.0], [2.0, 0.0, 0.0], [3.0, -0.002, 0.0]];
    let (_, curvature) = estimate(&Mesh::new(vertices, vec![[0, 2, 1], [0, 3, 2]]).unwrap());
    assert!(all_nan(&curvature, 0));
}

#[test]
fn nan_normal_makes_its_vertex_nan_only() {
    let surface = sphere(10.0, 3, UNIFORM);
    let topology = Topology::build(&surface.mesh);
    let mut normals = surface.normals.clone();
    normals[0] = [f64::NAN; 3];
    let curvature = principal_curvatures(&surface.mesh, &topology, &normals, 1).unwrap();
    assert!(all_nan(&curvature, 0));
    assert_eq!(curvature.undefined_count, 1);
    // Neighbours of the NaN vertex lose one sample but keep enough.
    assert!(topology
        .vertex_neighbors
        .row(0)
        .iter()
        .all(|&v| (curvature.kmax[v as usize] - 0.1).abs() < 1e-3));
}

#[test]
fn normals_of_any_length_are_scaled_to_unit() {
    let surface = sphere(10.0, 3, UNIFORM);
    let topology = Topology::build(&surface.mesh);
    let long: Vec<[f64; 3]> = surface.normals.iter().map(|n| n.map(|c| 3.0 * c)).collect();
    let curvature = principal_curvatures(&surface.mesh, &topology, &long, 1).unwrap();
    assert!(curvature.kmax.iter().all(|&k| (k - 0.1).abs() < 1e-9));
}
