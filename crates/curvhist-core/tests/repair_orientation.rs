//! Orientation: consistent per component, outward on closed components, counted.

mod common;

use common::repair::*;
use common::rng::Rng;
use curvhist_core::repair::{repair, RepairOptions, Repaired};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

fn repair_default(mesh: Mesh) -> Repaired {
    repair(mesh, RepairOptions::default()).expect("repairable mesh")
}

#[test]
fn flipped_cube_faces_are_flipped_back() {
    let (vertices, faces) = cube_parts();
    let mut scrambled = faces.clone();
    for f in [0, 5, 7] {
        scrambled[f] = flip(scrambled[f]);
    }
    let repaired = repair_default(Mesh::new(vertices, scrambled).unwrap());

    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    assert_eq!(repaired.report.flipped_faces, 3);
    assert_eq!(repaired.report.closed_components, 1);
}

#[test]
fn flipped_faces_in_a_soup_are_flipped_back() {
    let (vertices, faces) = cube_parts();
    let scrambled: Vec<[u32; 3]> = faces
        .iter()
        .enumerate()
        .map(|(f, &face)| if f % 3 == 1 { flip(face) } else { face })
        .collect();
    let repaired = repair_default(mesh(soup(&vertices, &scrambled)));

    assert_eq!(repaired.report.flipped_faces, 4);
    assert!(is_consistently_oriented(repaired.mesh.faces()));
    assert!((signed_volume(&repaired.mesh) - 1.0).abs() < 1e-12);
}

#[test]
fn inside_out_cube_is_turned_outward() {
    let (vertices, faces) = cube_parts();
    let inside_out: Vec<[u32; 3]> = faces.iter().map(|&face| flip(face)).collect();
    let repaired = repair_default(Mesh::new(vertices, inside_out).unwrap());

    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    assert_eq!(repaired.report.flipped_faces, 12);
}

#[test]
fn inside_out_cube_far_from_the_origin_is_turned_outward() {
    let (vertices, faces) = cube_parts();
    let far = translate(&vertices, [1e9, -2e9, 3e9]);
    let inside_out: Vec<[u32; 3]> = faces.iter().map(|&face| flip(face)).collect();
    let repaired = repair_default(Mesh::new(far, inside_out).unwrap());
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
}

#[test]
fn disjoint_components_are_oriented_independently() {
    let (vertices, faces) = cube_parts();
    let mut all_vertices = vertices.clone();
    all_vertices.extend(translate(&vertices, [5.0, 0.0, 0.0]));
    let mut all_faces = faces.clone();
    // The second cube is inside out, except for one face.
    all_faces.extend(faces.iter().enumerate().map(|(f, face)| {
        let shifted = face.map(|v| v + 8);
        if f == 4 {
            shifted
        } else {
            flip(shifted)
        }
    }));
    let repaired = repair_default(Mesh::new(all_vertices, all_faces).unwrap());

    assert_eq!(repaired.report.components, 2);
    assert_eq!(repaired.report.closed_components, 2);
    assert_eq!(repaired.report.flipped_faces, 11);
    assert_eq!(&repaired.mesh.faces()[..12], faces.as_slice());
    let second: Vec<[u32; 3]> = faces.iter().map(|face| face.map(|v| v + 8)).collect();
    assert_eq!(&repaired.mesh.faces()[12..], second.as_slice());
}

#[test]
fn open_strip_with_one_flipped_face_follows_the_majority() {
    let (vertices, faces) = strip_parts(5);
    let mut scrambled = faces.clone();
    scrambled[3] = flip(scrambled[3]);
    let repaired = repair_default(Mesh::new(vertices.clone(), scrambled).unwrap());

    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    assert_eq!(repaired.report.flipped_faces, 1);
    assert_eq!(repaired.report.components, 1);
    assert_eq!(repaired.report.closed_components, 0);
    assert_eq!(repaired.report.boundary_edges, 2 * 5 + 2);

    // Start face 0 is the odd one out: it is flipped, not the rest.
    let mut first_flipped = faces.clone();
    first_flipped[0] = flip(first_flipped[0]);
    let repaired = repair_default(Mesh::new(vertices, first_flipped).unwrap());
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    assert_eq!(repaired.report.flipped_faces, 1);
}

#[test]
fn non_manifold_book_is_counted_without_propagation() {
    // Three pages hinged on the edge from vertex 0 to vertex 1.
    let vertices =
        vec![[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.5], [-1.0, 0.0, 0.5], [0.0, 1.0, 0.5]];
    let faces = vec![[0, 1, 2], [0, 1, 3], [1, 0, 4]];
    let repaired = repair_default(Mesh::new(vertices, faces.clone()).unwrap());

    assert_eq!(repaired.report.non_manifold_edges, 1);
    assert_eq!(repaired.report.boundary_edges, 6);
    assert_eq!(repaired.report.components, 1);
    assert_eq!(repaired.report.closed_components, 0);
    assert_eq!(repaired.report.non_orientable_components, 0);
    assert_eq!(repaired.report.flipped_faces, 0);
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
}

#[test]
fn moebius_strip_is_non_orientable() {
    let repaired = repair_default(mesh(moebius_parts(12)));

    assert_eq!(repaired.report.components, 1);
    assert_eq!(repaired.report.non_orientable_components, 1);
    assert_eq!(repaired.report.closed_components, 0);
    assert_eq!(repaired.report.boundary_edges, 2 * 12);
    assert_eq!(repaired.mesh.face_count(), 24);
}

#[test]
fn torus_soup_with_scattered_flips_is_repaired() {
    let (vertices, faces) = torus_parts(24, 16);
    let mut rng = Rng::new(7);
    let scrambled: Vec<[u32; 3]> =
        faces.iter().map(|&face| if rng.below(3) == 0 { flip(face) } else { face }).collect();
    let flipped_in_input = scrambled.iter().zip(&faces).filter(|(a, b)| a != b).count();
    let repaired = repair_default(mesh(soup(&vertices, &scrambled)));

    assert_eq!(repaired.mesh.vertex_count(), vertices.len());
    assert_eq!(repaired.report.closed_components, 1);
    assert_eq!(repaired.report.flipped_faces, flipped_in_input);
    assert!(is_consistently_oriented(repaired.mesh.faces()));
    assert!(signed_volume(&repaired.mesh) > 0.0);
}

#[test]
fn orientation_can_be_switched_off() {
    let (vertices, faces) = cube_parts();
    let inside_out: Vec<[u32; 3]> = faces.iter().map(|&face| flip(face)).collect();
    let options = RepairOptions { weld: true, orient: false, ..Default::default() };
    let repaired = repair(Mesh::new(vertices, inside_out.clone()).unwrap(), options).unwrap();

    assert_eq!(repaired.mesh.faces(), inside_out.as_slice());
    assert_eq!(repaired.report, Default::default());
}

#[test]
fn the_topology_handed_back_is_that_of_the_repaired_mesh() {
    // A torus with scattered flips and a non-manifold book beside it: faces flipped after the
    // topology was built must leave every table as a fresh build finds it.
    let (mut vertices, mut faces) = torus_parts(24, 16);
    let mut rng = Rng::new(11);
    faces.iter_mut().filter(|_| rng.below(3) == 0).for_each(|face| *face = flip(*face));
    let base = vertices.len() as u32;
    vertices.extend([[5.0, 0.0, 0.0], [5.0, 0.0, 1.0], [6.0, 0.0, 0.5], [4.0, 0.0, 0.5]]);
    vertices.push([5.0, 1.0, 0.5]);
    faces.extend([[0, 1, 2], [0, 1, 3], [1, 0, 4]].map(|face| face.map(|v| v + base)));
    let repaired = repair_default(Mesh::new(vertices, faces).unwrap());
    assert!(repaired.report.flipped_faces > 0);
    assert_eq!(repaired.report.non_manifold_edges, 1);

    let kept = repaired.topology.expect("built for the orientation");
    let fresh = Topology::build(&repaired.mesh);
    assert_eq!(kept.vertex_neighbors, fresh.vertex_neighbors);
    assert_eq!(kept.vertex_faces, fresh.vertex_faces);
    assert_eq!(kept.face_neighbors, fresh.face_neighbors);
    assert_eq!(kept.boundary_vertex, fresh.boundary_vertex);
    assert_eq!(kept.mean_edge_length.to_bits(), fresh.mean_edge_length.to_bits());
    assert_eq!(kept.boundary_edge_count, repaired.report.boundary_edges);
}
