//! Sparse CAD-style tessellations built in code (every plane a few large triangles, no vertex
//! off a crease): the crease split must give exactly one region per planar face.

mod common;

use common::segmentation::grid_box;
use curvhist_core::segmentation::{segment, SegmentationOptions};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

/// A prism: the polygon `rings` (outer counter-clockwise, holes clockwise, in the xy plane)
/// extruded from z = 0 to `height`, the caps triangulated by `cap` (counter-clockwise
/// triangles of ring vertex indices, all rings concatenated). Faces: the top cap (face 0),
/// the bottom cap (1), then one wall per ring edge (2, 3, ...), each wall two triangles.
fn prism(rings: &[Vec<[f64; 2]>], cap: &[[u32; 3]], height: f64) -> (Mesh, Vec<u32>) {
    let points: Vec<[f64; 2]> = rings.iter().flatten().copied().collect();
    let n = points.len() as u32;
    let mut vertices: Vec<[f64; 3]> = points.iter().map(|p| [p[0], p[1], 0.0]).collect();
    vertices.extend(points.iter().map(|p| [p[0], p[1], height]));
    let mut faces = Vec::new();
    let mut truth = Vec::new();
    for &[a, b, c] in cap {
        faces.push([a + n, b + n, c + n]);
        truth.push(0);
        faces.push([a, c, b]);
        truth.push(1);
    }
    let mut start = 0u32;
    let mut wall = 2u32;
    for ring in rings {
        let len = ring.len() as u32;
        for k in 0..len {
            let (i, j) = (start + k, start + (k + 1) % len);
            faces.push([i, j, j + n]);
            faces.push([i, j + n, i + n]);
            truth.extend([wall, wall]);
            wall += 1;
        }
        start += len;
    }
    (Mesh::new(vertices, faces).expect("valid prism"), truth)
}

/// An L-shaped block: 8 planar faces (2 caps, 6 walls), 20 triangles.
fn l_block() -> (Mesh, Vec<u32>) {
    let outline =
        vec![[0.0, 0.0], [30.0, 0.0], [30.0, 10.0], [10.0, 10.0], [10.0, 30.0], [0.0, 30.0]];
    // Fan from the corner (0, 0), which sees the whole L.
    prism(&[outline], &[[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]], 7.0)
}

/// A square plate with a square through hole: 10 planar faces (2 caps, 4 outer and 4 inner
/// walls), 32 triangles, the caps' triangles long and thin.
fn plate_with_square_hole() -> (Mesh, Vec<u32>) {
    let outer = vec![[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [0.0, 40.0]];
    let hole = vec![[10.0, 10.0], [10.0, 30.0], [30.0, 30.0], [30.0, 10.0]];
    let cap =
        [[0, 1, 7], [0, 7, 4], [1, 2, 6], [1, 6, 7], [2, 3, 5], [2, 5, 6], [3, 0, 4], [3, 4, 5]];
    prism(&[outer, hole], &cap, 3.0)
}

/// Labels equal the truth up to renaming: one region per face, no face split or mixed.
fn assert_exact(labels: &[i32], truth: &[u32], what: &str) {
    let faces = *truth.iter().max().unwrap() as usize + 1;
    let mut label_of = vec![None; faces];
    let mut face_of = std::collections::HashMap::new();
    for (&label, &t) in labels.iter().zip(truth) {
        assert!(label >= 0, "{what}: unassigned face");
        assert_eq!(*label_of[t as usize].get_or_insert(label), label, "{what}: face {t} split");
        assert_eq!(*face_of.entry(label).or_insert(t), t, "{what}: region {label} mixed");
    }
    assert_eq!(face_of.len(), faces, "{what}: region count");
}

fn meshes() -> Vec<(&'static str, Mesh, Vec<u32>)> {
    let (cube, sides) = grid_box([1, 1, 1], 5.0);
    let (l, l_truth) = l_block();
    let (plate, plate_truth) = plate_with_square_hole();
    vec![("12-triangle box", cube, sides), ("L block", l, l_truth), ("plate", plate, plate_truth)]
}

#[test]
fn each_planar_face_is_one_region() {
    for (what, mesh, truth) in meshes() {
        let topology = Topology::build(&mesh);
        let result = segment(&mesh, &topology, &SegmentationOptions::default()).unwrap();
        assert_exact(&result.labels, &truth, what);
        assert!(result.tree[0].creases, "{what}: root not split along creases");
        let faces: usize = result.regions.iter().map(|r| r.face_count).sum();
        assert_eq!(faces, mesh.face_count(), "{what}");
        for region in &result.regions {
            for &other in &region.neighbors {
                assert!(result.regions[other as usize].neighbors.contains(&region.label));
            }
        }
    }
}

#[test]
fn without_the_crease_split_a_sparse_mesh_is_one_region() {
    let options = SegmentationOptions { crease_split: false, ..Default::default() };
    for (what, mesh, _) in meshes() {
        let topology = Topology::build(&mesh);
        let result = segment(&mesh, &topology, &options).unwrap();
        assert_eq!(result.regions.len(), 1, "{what}");
    }
}

#[test]
fn the_box_sides_have_four_neighbours() {
    let (mesh, _) = grid_box([1, 1, 1], 5.0);
    let topology = Topology::build(&mesh);
    let result = segment(&mesh, &topology, &SegmentationOptions::default()).unwrap();
    assert_eq!(result.regions.len(), 6);
    assert!(result.regions.iter().all(|r| r.neighbors.len() == 4 && r.face_count == 2));
}

#[test]
fn scaled_and_moved_copies_give_the_same_labels() {
    for (what, mesh, _) in meshes() {
        let topology = Topology::build(&mesh);
        let labels = segment(&mesh, &topology, &SegmentationOptions::default()).unwrap().labels;
        let moved: Vec<[f64; 3]> = mesh
            .vertices()
            .iter()
            .map(|p| [3.5 * p[0] - 7.0, 3.5 * p[1] + 2.0, 3.5 * p[2]])
            .collect();
        let copy = Mesh::new(moved, mesh.faces().to_vec()).unwrap();
        let copy_topology = Topology::build(&copy);
        let again = segment(&copy, &copy_topology, &SegmentationOptions::default()).unwrap();
        assert_eq!(labels, again.labels, "{what}");
    }
}

#[test]
fn deterministic_whatever_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            meshes()
                .into_iter()
                .map(|(_, mesh, _)| {
                    let topology = Topology::build(&mesh);
                    segment(&mesh, &topology, &SegmentationOptions::default()).unwrap().labels
                })
                .collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}
