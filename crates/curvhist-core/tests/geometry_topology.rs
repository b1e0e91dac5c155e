//! Topology: exact answers on small meshes, invariants (Euler characteristic, sorted symmetric
//! rows) on analytic meshes, and no panic on degenerate input.

mod common;

use common::analytic::{cylinder, plane, sphere, torus, Tessellation};
use curvhist_core::topology::{Csr, RingScratch, Topology};
use curvhist_core::Mesh;

const IRREGULAR: Tessellation = Tessellation::Irregular { seed: 7 };

fn rows(csr: &Csr) -> Vec<Vec<u32>> {
    (0..csr.len()).map(|i| csr.row(i).to_vec()).collect()
}

fn tetrahedron() -> Mesh {
    let s = 1.0 / 2f64.sqrt();
    let vertices = vec![[1.0, 0.0, -s], [-1.0, 0.0, -s], [0.0, 1.0, s], [0.0, -1.0, s]];
    Mesh::new(vertices, vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]).unwrap()
}

#[test]
fn tetrahedron_is_complete_and_closed() {
    let topology = Topology::build(&tetrahedron());
    assert_eq!(
        rows(&topology.vertex_neighbors),
        vec![vec![1, 2, 3], vec![0, 2, 3], vec![0, 1, 3], vec![0, 1, 2]]
    );
    assert_eq!(
        rows(&topology.vertex_faces),
        vec![vec![0, 1, 2], vec![0, 1, 3], vec![0, 2, 3], vec![1, 2, 3]]
    );
    assert_eq!(
        rows(&topology.face_neighbors),
        vec![vec![1, 2, 3], vec![0, 2, 3], vec![0, 1, 3], vec![0, 1, 2]]
    );
    assert_eq!(topology.boundary_vertex, vec![false; 4]);
    assert_eq!(
        (topology.edge_count, topology.boundary_edge_count, topology.non_manifold_edge_count),
        (6, 0, 0)
    );
    assert!((topology.mean_edge_length - 2.0).abs() < 1e-12);
}

#[test]
fn two_triangles_have_a_boundary_of_four_edges() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let topology = Topology::build(&Mesh::new(vertices, vec![[0, 1, 2], [0, 2, 3]]).unwrap());
    assert_eq!(
        rows(&topology.vertex_neighbors),
        vec![vec![1, 2, 3], vec![0, 2], vec![0, 1, 3], vec![0, 2]]
    );
    assert_eq!(rows(&topology.vertex_faces), vec![vec![0, 1], vec![0], vec![0, 1], vec![1]]);
    assert_eq!(rows(&topology.face_neighbors), vec![vec![1], vec![0]]);
    assert_eq!(topology.boundary_vertex, vec![true; 4]);
    assert_eq!(
        (topology.edge_count, topology.boundary_edge_count, topology.non_manifold_edge_count),
        (5, 4, 0)
    );
    assert!((topology.mean_edge_length - (4.0 + 2f64.sqrt()) / 5.0).abs() < 1e-12);
}

#[test]
fn book_of_three_pages_has_one_non_manifold_edge() {
    let vertices =
        vec![[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]];
    let topology =
        Topology::build(&Mesh::new(vertices, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap());
    assert_eq!(rows(&topology.face_neighbors), vec![vec![1, 2], vec![0, 2], vec![0, 1]]);
    assert_eq!(rows(&topology.vertex_neighbors)[0], vec![1, 2, 3, 4]);
    assert_eq!(rows(&topology.vertex_neighbors)[2], vec![0, 1]);
    assert_eq!(
        (topology.edge_count, topology.boundary_edge_count, topology.non_manifold_edge_count),
        (7, 6, 1)
    );
    // The spine has three faces, so it is not a boundary edge; its ends are on the page edges.
    assert_eq!(topology.boundary_vertex, vec![true; 5]);
}

#[test]
fn isolated_vertex_has_empty_rows() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 5.0, 5.0]];
    let topology = Topology::build(&Mesh::new(vertices, vec![[0, 1, 2]]).unwrap());
    assert!(topology.vertex_neighbors.row(3).is_empty());
    assert!(topology.vertex_faces.row(3).is_empty());
    assert!(!topology.boundary_vertex[3]);
    assert_eq!(topology.vertex_neighbors.len(), 4);
    assert_eq!(rows(&topology.face_neighbors), vec![Vec::<u32>::new()]);
}

#[test]
fn degenerate_faces_do_not_panic_or_create_self_loops() {
    let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let faces = vec![[0, 1, 2], [1, 1, 2], [3, 3, 3], [2, 1, 3]];
    let topology = Topology::build(&Mesh::new(vertices, faces).unwrap());
    for v in 0..4 {
        assert!(!topology.vertex_neighbors.row(v).contains(&(v as u32)));
    }
    // The sliver [1, 1, 2] lists vertex 1 once and touches both real faces along edge 1-2.
    assert_eq!(rows(&topology.vertex_faces)[1], vec![0, 1, 3]);
    assert_eq!(rows(&topology.face_neighbors)[1], vec![0, 3]);
    assert_eq!(rows(&topology.face_neighbors)[2], Vec::<u32>::new());
    assert_eq!(topology.non_manifold_edge_count, 1);
}

#[test]
fn only_fully_degenerate_faces_give_no_edges() {
    let topology = Topology::build(&Mesh::new(vec![[0.0; 3]], vec![[0, 0, 0]]).unwrap());
    assert_eq!(topology.edge_count, 0);
    assert!(topology.mean_edge_length.is_nan());
}

#[test]
fn euler_characteristic_of_closed_surfaces() {
    for (name, mesh, characteristic) in [
        ("icosphere", sphere(10.0, 3, Tessellation::Uniform).mesh, 2),
        ("cube sphere", sphere(10.0, 12, IRREGULAR).mesh, 2),
        ("torus", torus(10.0, 3.0, 40, 16, IRREGULAR).mesh, 0),
    ] {
        let topology = Topology::build(&mesh);
        let euler =
            mesh.vertex_count() as i64 - topology.edge_count as i64 + mesh.face_count() as i64;
        assert_eq!(euler, characteristic, "{name}");
        assert_eq!(topology.boundary_edge_count, 0, "{name}");
        assert_eq!(topology.non_manifold_edge_count, 0, "{name}");
        assert_eq!(2 * topology.edge_count, 3 * mesh.face_count(), "{name}");
        assert!(topology.face_neighbors.offsets.windows(2).all(|w| w[1] - w[0] == 3), "{name}");
    }
}

#[test]
fn open_cylinder_boundary_is_its_two_rims() {
    let around = 24;
    let topology = Topology::build(&cylinder(5.0, 20.0, around, 10, IRREGULAR).mesh);
    assert_eq!(topology.boundary_edge_count, 2 * around);
    assert_eq!(topology.boundary_vertex.iter().filter(|&&b| b).count(), 2 * around);
}

#[test]
fn rows_are_sorted_symmetric_and_consistent_with_faces() {
    let mesh = torus(10.0, 3.0, 30, 12, IRREGULAR).mesh;
    let topology = Topology::build(&mesh);
    let neighbors = &topology.vertex_neighbors;
    for v in 0..neighbors.len() {
        assert!(neighbors.row(v).windows(2).all(|w| w[0] < w[1]));
        for &w in neighbors.row(v) {
            assert!(neighbors.row(w as usize).contains(&(v as u32)));
        }
    }
    for (f, face) in mesh.faces().iter().enumerate() {
        for &v in face {
            assert!(topology.vertex_faces.row(v as usize).contains(&(f as u32)));
        }
    }
    let ring_lengths: f64 = (0..neighbors.len()).map(|v| neighbors.row(v).len() as f64).sum();
    assert_eq!(ring_lengths as usize, 2 * topology.edge_count);
}

#[test]
fn two_components_are_independent() {
    let one = tetrahedron();
    let (mut vertices, mut faces) = one.clone().into_parts();
    vertices.extend(one.vertices().iter().map(|p| [p[0] + 10.0, p[1], p[2]]));
    faces.extend(one.faces().iter().map(|f| f.map(|v| v + 4)));
    let topology = Topology::build(&Mesh::new(vertices, faces).unwrap());
    assert_eq!(topology.edge_count, 12);
    assert_eq!(topology.vertex_neighbors.row(5), &[4, 6, 7]);
    assert_eq!(topology.face_neighbors.row(4), &[5, 6, 7]);
}

#[test]
fn ring_neighborhoods_grow_like_the_hexagonal_lattice() {
    let cells = 12;
    let topology = Topology::build(&plane(1.0, cells, Tessellation::Uniform).mesh);
    let centre = (cells / 2) * (cells + 1) + cells / 2;
    let mut scratch = RingScratch::new();
    for (rings, expected) in [(0, 0), (1, 6), (2, 18), (3, 36), (4, 60)] {
        let ring = topology.ring_neighborhood(centre, rings, &mut scratch).to_vec();
        assert_eq!(ring.len(), expected, "rings = {rings}");
        assert!(!ring.contains(&(centre as u32)));
        let mut unique = ring.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), ring.len());
    }
    assert!(topology.ring_neighborhood(10_000, 2, &mut scratch).is_empty());
}

/// A fan of `k` triangles around the edge (0, 1): vertices 0, 1 and one apex per triangle.
fn fan(k: u32) -> Mesh {
    let mut vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let angle = |i: u32| std::f64::consts::TAU * f64::from(i) / f64::from(k);
    vertices.extend((0..k).map(|i| [0.5, angle(i).cos(), angle(i).sin()]));
    Mesh::new(vertices, (0..k).map(|i| [0, 1, i + 2]).collect()).unwrap()
}

#[test]
fn offsets_of_a_fan_are_exact_32_bit_prefix_sums() {
    let topology = Topology::try_build(&fan(5)).unwrap();
    // each of the 5 faces shares the edge (0, 1) with the 4 others
    assert_eq!(topology.face_neighbors.offsets, vec![0, 4, 8, 12, 16, 20]);
    assert_eq!(topology.face_neighbors.row(2), &[0, 1, 3, 4]);
    assert_eq!(topology.vertex_faces.offsets, vec![0, 5, 10, 11, 12, 13, 14, 15]);
    assert_eq!(topology.non_manifold_edge_count, 1);
    assert_eq!(topology.vertex_faces.row_start(2), 10);
}

#[test]
fn a_face_adjacency_beyond_32_bits_is_an_error_not_a_panic() {
    // 65537 faces on one edge: 65537 * 65536 = 2^32 + 65536 face-neighbour entries
    let error = Topology::try_build(&fan(65_537)).unwrap_err();
    assert!(
        matches!(error, curvhist_core::Error::TopologyTooLarge { entries: 4_295_032_832, .. }),
        "{error:?}"
    );
    assert!(error.to_string().contains("face adjacencies"), "{error}");
}
