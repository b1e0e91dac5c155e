//! The repaired mesh does not depend on the run or on the number of threads.

mod common;

use common::repair::*;
use common::rng::Rng;
use curvhist_core::repair::{repair, RepairOptions, RepairReport};
use curvhist_core::Vec3;

type Outcome = (Vec<Vec3>, Vec<[u32; 3]>, RepairReport, Vec<u32>, Vec<u32>);

/// Two tori, one shifted, as a shuffled soup with flipped, duplicated and degenerate faces.
fn messy_soup() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (vertices, faces) = torus_parts(60, 40);
    let mut all_vertices = vertices.clone();
    all_vertices.extend(translate(&vertices, [10.0, 0.0, 0.0]));
    let mut all_faces = faces.clone();
    all_faces.extend(faces.iter().map(|face| face.map(|v| v + vertices.len() as u32)));
    let mut rng = Rng::new(42);
    for f in (1..all_faces.len()).rev() {
        all_faces.swap(f, rng.below(f + 1));
    }
    for face in &mut all_faces {
        if rng.below(4) == 0 {
            *face = flip(*face);
        }
    }
    for _ in 0..100 {
        let duplicate = all_faces[rng.below(all_faces.len())];
        all_faces.push(duplicate);
    }
    all_faces.push([0, 0, 1]);
    soup(&all_vertices, &all_faces)
}

fn run() -> Outcome {
    let repaired = repair(mesh(messy_soup()), RepairOptions::default()).unwrap();
    let (vertices, faces) = repaired.mesh.into_parts();
    (vertices, faces, repaired.report, repaired.vertex_map, repaired.face_origin)
}

fn run_on_threads(threads: usize) -> Outcome {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(run)
}

#[test]
fn same_result_twice() {
    let first = run();
    assert_eq!(first.2.components, 2);
    assert_eq!(first.2.closed_components, 2);
    assert_eq!(first.2.duplicate_faces, 100);
    assert_eq!(first.2.degenerate_faces, 1);
    assert!(is_consistently_oriented(&first.1));
    assert_eq!(first, run());
}

#[test]
fn same_result_on_any_number_of_threads() {
    let single = run_on_threads(1);
    for threads in [2, 3, 8] {
        assert_eq!(single, run_on_threads(threads), "{threads} threads");
    }
}
