//! Welding, degenerate and duplicate faces, unreferenced vertices, maps back to the input.

mod common;

use common::repair::*;
use curvhist_core::repair::{repair, RepairOptions, RepairReport};
use curvhist_core::{Error, Mesh};

#[test]
fn cube_soup_welds_to_eight_vertices_and_twelve_faces() {
    let (vertices, faces) = cube_parts();
    let repaired = repair(mesh(soup(&vertices, &faces)), RepairOptions::default()).unwrap();

    assert_eq!(repaired.mesh.vertex_count(), 8);
    assert_eq!(repaired.mesh.face_count(), 12);
    assert_eq!(repaired.report.welded_vertices, 36 - 8);
    assert_eq!(repaired.report.components, 1);
    assert_eq!(repaired.report.closed_components, 1);
    assert_eq!(repaired.report.boundary_edges, 0);
    assert!((signed_volume(&repaired.mesh) - 1.0).abs() < 1e-12);
    assert_eq!(repaired.face_origin, (0..12).collect::<Vec<u32>>());
    // Every soup vertex maps to the welded vertex at the same position.
    let soup_vertices = soup(&vertices, &faces).0;
    for (input, &output) in repaired.vertex_map.iter().enumerate() {
        assert_eq!(repaired.mesh.vertices()[output as usize], soup_vertices[input]);
    }
}

#[test]
fn mesh_needing_no_repair_is_returned_unchanged() {
    let (vertices, faces) = cube_parts();
    let repaired = repair(mesh(cube_parts()), RepairOptions::default()).unwrap();

    assert_eq!(repaired.mesh.vertices(), vertices.as_slice());
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    assert_eq!(repaired.vertex_map, (0..8).collect::<Vec<u32>>());
    assert_eq!(repaired.face_origin, (0..12).collect::<Vec<u32>>());
    let expected = RepairReport { components: 1, closed_components: 1, ..Default::default() };
    assert_eq!(repaired.report, expected);
}

#[test]
fn larger_mesh_needing_no_repair_is_returned_unchanged() {
    let (vertices, faces) = torus_parts(40, 30);
    let repaired = repair(mesh(torus_parts(40, 30)), RepairOptions::default()).unwrap();

    assert_eq!(repaired.mesh.vertices(), vertices.as_slice());
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    let expected = RepairReport { components: 1, closed_components: 1, ..Default::default() };
    assert_eq!(repaired.report, expected);
}

#[test]
fn negative_zero_welds_with_positive_zero() {
    let vertices = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-0.0, 0.0, -0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    ];
    let faces = vec![[0, 1, 2], [3, 4, 5]];
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default()).unwrap();

    assert_eq!(repaired.mesh.vertex_count(), 4);
    assert_eq!(repaired.report.welded_vertices, 2);
    assert_eq!(repaired.vertex_map, vec![0, 1, 2, 0, 2, 3]);
    assert_eq!(repaired.mesh.faces(), &[[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn nearly_equal_vertices_are_not_welded() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1e-300, 0.0, 0.0]];
    let faces = vec![[0, 1, 2], [3, 2, 1]];
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default()).unwrap();
    assert_eq!(repaired.mesh.vertex_count(), 4);
    assert_eq!(repaired.report.welded_vertices, 0);
}

#[test]
fn weld_can_be_switched_off() {
    let (vertices, faces) = cube_parts();
    let options = RepairOptions { weld: false, orient: true, ..Default::default() };
    let repaired = repair(mesh(soup(&vertices, &faces)), options).unwrap();

    assert_eq!(repaired.mesh.vertex_count(), 36);
    assert_eq!(repaired.report.welded_vertices, 0);
    assert_eq!(repaired.report.components, 12);
    assert_eq!(repaired.report.boundary_edges, 36);
}

#[test]
fn degenerate_and_duplicate_faces_are_dropped_and_counted() {
    let (mut vertices, cube_faces) = cube_parts();
    vertices.push([2.0, 0.0, 0.0]); // 8: collinear with vertices 0 and 1
    let mut faces = cube_faces.clone();
    faces.push([0, 0, 1]); // 12: repeated vertex
    faces.push([0, 1, 8]); // 13: zero area
    faces.push([4, 5, 6]); // 14: exact repeat of face 2
    faces.push([1, 0, 2]); // 15: face 0 in the other orientation
    faces.push([2, 3, 1]); // 16: face 1 rotated
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default()).unwrap();

    assert_eq!(repaired.report.degenerate_faces, 2);
    assert_eq!(repaired.report.duplicate_faces, 3);
    assert_eq!(repaired.report.unreferenced_vertices, 1);
    assert_eq!(repaired.report.flipped_faces, 0);
    assert_eq!(repaired.mesh.faces(), cube_faces.as_slice());
    assert_eq!(repaired.face_origin, (0..12).collect::<Vec<u32>>());
    assert_eq!(repaired.vertex_map[8], u32::MAX);
}

#[test]
fn duplicates_around_a_vertex_of_many_faces_keep_the_first_of_each_set() {
    // A fan of 60 triangles around vertex 0 (the smallest vertex of every face: more faces
    // than are compared pair by pair), each third one repeated later in another rotation or
    // orientation: the later copies are dropped, the first of each set kept in order.
    let rim = 60u32;
    let mut vertices = vec![[0.0, 0.0, 1.0]];
    for i in 0..rim {
        let angle = std::f64::consts::TAU * f64::from(i) / f64::from(rim);
        vertices.push([angle.cos(), angle.sin(), 0.0]);
    }
    let fan: Vec<[u32; 3]> = (0..rim).map(|i| [0, 1 + i, 1 + (i + 1) % rim]).collect();
    let mut faces = fan.clone();
    for (i, &[a, b, c]) in fan.iter().enumerate().step_by(3) {
        faces.push(if i % 2 == 0 { [b, c, a] } else { [a, c, b] });
    }
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default()).unwrap();

    assert_eq!(repaired.report.duplicate_faces, 20);
    assert_eq!(repaired.face_origin, (0..rim).collect::<Vec<u32>>());
    assert_eq!(repaired.mesh.face_count(), rim as usize);
}

#[test]
fn faces_made_degenerate_by_welding_are_dropped() {
    // Vertex 3 coincides with vertex 1: face [1, 2, 3] collapses once welded.
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];
    let faces = vec![[0, 1, 2], [1, 2, 3]];
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default()).unwrap();

    assert_eq!(repaired.report.welded_vertices, 1);
    assert_eq!(repaired.report.degenerate_faces, 1);
    assert_eq!(repaired.mesh.faces(), &[[0, 1, 2]]);
    assert_eq!(repaired.vertex_map, vec![0, 1, 2, 1]);
}

#[test]
fn unreferenced_vertices_are_dropped_keeping_order() {
    let vertices = vec![
        [9.0, 9.0, 9.0], // unreferenced
        [0.0, 0.0, 0.0],
        [7.0, 7.0, 7.0], // unreferenced
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [8.0, 8.0, 8.0], // unreferenced
    ];
    let faces = vec![[1, 3, 4]];
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default()).unwrap();

    assert_eq!(repaired.report.unreferenced_vertices, 3);
    assert_eq!(repaired.vertex_map, vec![u32::MAX, 0, u32::MAX, 1, 2, u32::MAX]);
    assert_eq!(repaired.mesh.vertices(), &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    assert_eq!(repaired.mesh.faces(), &[[0, 1, 2]]);
}

#[test]
fn all_degenerate_input_is_an_empty_mesh_error() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]];
    let faces = vec![[0, 1, 2], [0, 0, 1], [2, 2, 2]];
    let result = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default());
    assert_eq!(result.unwrap_err(), Error::EmptyMesh);
}

#[test]
fn faces_degenerate_only_after_welding_are_an_empty_mesh_error() {
    let vertices = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let faces = vec![[0, 1, 2]];
    let result = repair(Mesh::new(vertices, faces).unwrap(), RepairOptions::default());
    assert_eq!(result.unwrap_err(), Error::EmptyMesh);
}
