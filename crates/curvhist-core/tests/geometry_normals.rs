//! Face and vertex normals: orientation, exactness of Max (1999) on spheres, NaN where undefined.

mod common;

use common::analytic::{line_angle_degrees, sphere, Tessellation};
use curvhist_core::normals::{face_normals, vertex_normals, NormalWeighting};
use curvhist_core::topology::Topology;
use curvhist_core::vec3::dot;
use curvhist_core::Mesh;

const ALL: [NormalWeighting; 3] =
    [NormalWeighting::Area, NormalWeighting::Angle, NormalWeighting::Max];

fn is_nan_vector(v: [f64; 3]) -> bool {
    v.iter().all(|c| c.is_nan())
}

#[test]
fn face_normal_follows_the_right_hand_rule() {
    let vertices = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]];
    let mesh = Mesh::new(vertices, vec![[0, 1, 2], [0, 2, 1]]).unwrap();
    assert_eq!(face_normals(&mesh), vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]);
}

#[test]
fn degenerate_face_and_isolated_vertex_give_nan() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [9.0, 9.0, 9.0]];
    let mesh = Mesh::new(vertices, vec![[0, 1, 2]]).unwrap();
    let topology = Topology::build(&mesh);
    assert!(is_nan_vector(face_normals(&mesh)[0]));
    for weighting in ALL {
        let normals = vertex_normals(&mesh, &topology, weighting);
        assert!(normals.iter().all(|&n| is_nan_vector(n)), "{weighting:?}");
    }
}

#[test]
fn degenerate_neighbour_face_is_ignored() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]];
    // Face 1 has a zero-length edge (vertices 0 and 3 coincide).
    let mesh = Mesh::new(vertices, vec![[0, 1, 2], [0, 3, 1]]).unwrap();
    let topology = Topology::build(&mesh);
    for weighting in ALL {
        let normals = vertex_normals(&mesh, &topology, weighting);
        assert_eq!(normals[0], [0.0, 0.0, 1.0], "{weighting:?}");
        assert_eq!(normals[1], [0.0, 0.0, 1.0], "{weighting:?}");
    }
}

#[test]
fn max_weighting_is_exact_on_an_irregular_sphere() {
    let surface = sphere(10.0, 20, Tessellation::Irregular { seed: 3 });
    let topology = Topology::build(&surface.mesh);
    let worst_angle = |weighting| {
        let normals = vertex_normals(&surface.mesh, &topology, weighting);
        normals
            .iter()
            .zip(&surface.normals)
            .map(|(&n, &truth)| line_angle_degrees(n, truth))
            .fold(0.0, f64::max)
    };
    // Exact up to rounding (about 1e-6 degrees here), against degrees for the others.
    assert!(worst_angle(NormalWeighting::Max) < 1e-4);
    // The others are off by degrees on irregular meshes.
    assert!(worst_angle(NormalWeighting::Area) > 1e-3);
    assert!(worst_angle(NormalWeighting::Angle) > 1e-3);
}

#[test]
fn all_weightings_point_outward_on_a_closed_surface() {
    let surface = sphere(10.0, 3, Tessellation::Uniform);
    let topology = Topology::build(&surface.mesh);
    for weighting in ALL {
        let normals = vertex_normals(&surface.mesh, &topology, weighting);
        let outward =
            normals.iter().zip(&surface.normals).all(|(&n, &truth)| dot(n, truth) > 0.999);
        assert!(outward, "{weighting:?}");
    }
}
