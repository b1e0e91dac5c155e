//! Welding within a tolerance: near-duplicate copies merge, distinct vertices never do, the
//! result is in first-occurrence order and independent of the thread count.

mod common;

use common::repair::*;
use curvhist_core::repair::{repair, RepairOptions};
use curvhist_core::{Error, Mesh, Vec3};

fn tolerant(relative: f64) -> RepairOptions {
    RepairOptions { weld_tolerance: relative, ..Default::default() }
}

/// A soup of the torus whose copies of one vertex differ by up to `jitter` in each coordinate.
fn jittered_torus_soup(jitter: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (vertices, faces) = soup_of_torus();
    let mut random = common::rng::Rng::new(7);
    let moved = vertices.iter().map(|p| p.map(|c| c + random.symmetric(jitter))).collect();
    (moved, faces)
}

fn soup_of_torus() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (vertices, faces) = torus_parts(24, 16);
    soup(&vertices, &faces)
}

#[test]
fn near_duplicate_soup_welds_to_the_indexed_mesh() {
    let (indexed_vertices, indexed_faces) = torus_parts(24, 16);
    let (vertices, faces) = jittered_torus_soup(1e-12);
    let exact_only = repair(mesh((vertices.clone(), faces.clone())), tolerant(0.0)).unwrap();
    assert_eq!(exact_only.report.components, indexed_faces.len(), "no copy is bit-identical");

    let repaired = repair(mesh((vertices, faces)), tolerant(1e-9)).unwrap();
    assert_eq!(repaired.mesh.vertex_count(), indexed_vertices.len());
    assert_eq!(repaired.mesh.face_count(), indexed_faces.len());
    assert_eq!(
        repaired.report.near_welded_vertices,
        3 * indexed_faces.len() - indexed_vertices.len()
    );
    assert_eq!(repaired.report.welded_vertices, repaired.report.near_welded_vertices);
    assert_eq!((repaired.report.components, repaired.report.closed_components), (1, 1));
    assert_eq!(repaired.report.boundary_edges, 0);
}

#[test]
fn kept_vertices_are_the_first_copies_in_input_order() {
    let (vertices, faces) = jittered_torus_soup(1e-12);
    let repaired = repair(mesh((vertices.clone(), faces)), tolerant(1e-9)).unwrap();
    // Walking the input, each vertex either maps to an earlier kept one or is the next kept.
    let mut next_new = 0u32;
    for (input, &output) in repaired.vertex_map.iter().enumerate() {
        if output == next_new {
            assert_eq!(repaired.mesh.vertices()[output as usize], vertices[input]);
            next_new += 1;
        } else {
            assert!(output < next_new, "vertex {input} maps to a later vertex");
        }
    }
    assert_eq!(next_new as usize, repaired.mesh.vertex_count());
}

#[test]
fn vertices_farther_apart_than_the_tolerance_stay_apart() {
    // The torus's shortest edge is far above 1e-9 of the diagonal: nothing may merge.
    let (vertices, faces) = torus_parts(24, 16);
    let repaired = repair(mesh((vertices.clone(), faces.clone())), tolerant(1e-9)).unwrap();
    assert_eq!(repaired.mesh.vertices(), vertices.as_slice());
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
    assert_eq!(repaired.report.near_welded_vertices, 0);
    // Copies 1e-6 apart are beyond a 1e-9 tolerance (diagonal about 3): the soup stays a soup.
    let (jittered, soup_faces) = jittered_torus_soup(1e-6);
    let apart = repair(mesh((jittered, soup_faces)), tolerant(1e-9)).unwrap();
    assert_eq!(apart.report.components, faces.len());
}

#[test]
fn a_point_within_the_tolerance_merges_and_one_beyond_does_not() {
    // Diagonal of the unit triangle's box is sqrt(2): tolerance 0.01 of it.
    let tolerance = 0.01 * 2f64.sqrt();
    let vertices = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0 + 0.5 * tolerance, 0.0, 0.0],
        [0.0, 1.0 + 1.5 * tolerance, 0.0],
    ];
    let faces = vec![[0, 1, 2], [0, 3, 4]];
    let repaired = repair(Mesh::new(vertices, faces).unwrap(), tolerant(0.01)).unwrap();
    assert_eq!(repaired.vertex_map, vec![0, 1, 2, 1, 3]);
    assert_eq!(repaired.report.near_welded_vertices, 1);
}

#[test]
fn weld_is_independent_of_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| repair(mesh(jittered_torus_soup(1e-12)), tolerant(1e-9)).unwrap())
    };
    let (one, four) = (run(1), run(4));
    assert_eq!(one.mesh.vertices(), four.mesh.vertices());
    assert_eq!(one.mesh.faces(), four.mesh.faces());
    assert_eq!(one.vertex_map, four.vertex_map);
}

#[test]
fn negative_or_infinite_tolerance_is_refused() {
    for bad in [-1e-9, f64::NAN, f64::INFINITY] {
        let result = repair(mesh(cube_parts()), tolerant(bad));
        assert!(matches!(result, Err(Error::InvalidParameter(_))), "{bad}");
    }
}

#[test]
fn a_close_pair_among_many_vertices_of_equal_x_is_welded() {
    // A 20 x 20 grid in the plane x = 0, so that every vertex has hundreds of successors of
    // equal x (more than the parallel sweep compares), and one extra vertex very close to
    // vertex 210, far from it in input order.
    let mut vertices: Vec<Vec3> =
        (0..400).map(|i| [0.0, f64::from(i % 20), f64::from(i / 20)]).collect();
    vertices.push([0.0, 10.0, 10.0 + 1e-12]);
    let mut faces = Vec::new();
    for row in 0..19u32 {
        for column in 0..19u32 {
            let corner = row * 20 + column;
            faces.push([corner, corner + 1, corner + 21]);
            faces.push([corner, corner + 21, corner + 20]);
        }
    }
    faces[0] = [400, 1, 21]; // the extra vertex replaces vertex 0 in the first face
    let mesh = Mesh::new(vertices, faces).unwrap();
    let repaired = repair(mesh, tolerant(1e-9)).unwrap();
    assert_eq!(repaired.report.near_welded_vertices, 1);
    assert_eq!(repaired.vertex_map[400], repaired.vertex_map[210]);
}

#[test]
fn copies_in_an_indexed_mesh_are_welded() {
    // Fewer vertices than faces, as a PLY file holds them: the weld first tries to prove all
    // vertices apart; one exact and one near copy must make it weld as usual.
    let (vertices, faces) = torus_parts(24, 16);
    let (count, near) = (vertices.len() as u32, vertices[9].map(|c| c + 1e-12));
    let mut with_copies = vertices.clone();
    with_copies.extend([vertices[5], near]);
    let mut copied_faces = faces.clone();
    for (original, copy) in [(5, count), (9, count + 1)] {
        let face = copied_faces.iter_mut().find(|face| face.contains(&original)).unwrap();
        face.iter_mut().filter(|v| **v == original).for_each(|v| *v = copy);
    }
    let repaired = repair(Mesh::new(with_copies, copied_faces).unwrap(), tolerant(1e-9)).unwrap();
    assert_eq!(repaired.report.welded_vertices, 2);
    assert_eq!(repaired.report.near_welded_vertices, 1);
    assert_eq!(repaired.vertex_map[count as usize..], [5, 9]);
    assert_eq!(repaired.mesh.faces(), faces.as_slice());
}
