//! Segmentation of a box built in code: each side must come out as exactly one region.

mod segmentation_support;

use curvhist_core::histogram::HistogramSpec;
use curvhist_core::segmentation::{segment, segment_values, NodeOutcome, SegmentationOptions};
use curvhist_core::topology::Topology;
use curvhist_core::Error;
use segmentation_support::grid_box;

fn box_segmentation(options: &SegmentationOptions) -> (Vec<i32>, Vec<u32>, usize) {
    let (mesh, sides) = grid_box([20, 16, 12], 0.5);
    let topology = Topology::build(&mesh);
    let result = segment(&mesh, &topology, options).expect("segmentation");
    (result.labels, sides, result.regions.len())
}

#[test]
fn each_side_is_one_region() {
    let (labels, sides, count) = box_segmentation(&SegmentationOptions::default());
    assert_eq!(count, 6);
    let mut label_of_side = [None; 6];
    for (&label, &side) in labels.iter().zip(&sides) {
        assert!(label >= 0);
        let known = label_of_side[side as usize].get_or_insert(label);
        assert_eq!(*known, label, "side {side} split or mixed");
    }
    let mut distinct: Vec<i32> = label_of_side.iter().map(|l| l.unwrap()).collect();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), 6);
}

#[test]
fn every_side_has_four_neighbours_and_the_tree_splits_at_the_root() {
    let (mesh, _sides) = grid_box([20, 16, 12], 0.5);
    let topology = Topology::build(&mesh);
    let result = segment(&mesh, &topology, &SegmentationOptions::default()).unwrap();
    for region in &result.regions {
        assert_eq!(region.neighbors.len(), 4, "region {}", region.label);
        for &other in &region.neighbors {
            assert!(result.regions[other as usize].neighbors.contains(&region.label));
        }
    }
    assert_eq!(result.tree[0].outcome, NodeOutcome::Split);
    assert_eq!(result.tree[0].children.len(), 6);
    let faces: usize = result.regions.iter().map(|r| r.face_count).sum();
    assert_eq!(faces, mesh.face_count());
}

#[test]
fn keep_edges_leaves_the_edge_bands_unassigned() {
    let options = SegmentationOptions { keep_edges: true, ..Default::default() };
    let (labels, sides, _) = box_segmentation(&options);
    let edge = labels.iter().filter(|&&l| l < 0).count();
    assert!(edge > 0 && edge < labels.len() / 2);
    // The cores are pure.
    let mut side_of_label = std::collections::HashMap::new();
    for (&label, &side) in labels.iter().zip(&sides) {
        if label >= 0 {
            assert_eq!(*side_of_label.entry(label).or_insert(side), side);
        }
    }
}

#[test]
fn deterministic_whatever_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| box_segmentation(&SegmentationOptions::default()).0)
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn invalid_options_and_inputs_are_errors() {
    let (mesh, _) = grid_box([4, 4, 4], 1.0);
    let topology = Topology::build(&mesh);
    let invalid = [
        SegmentationOptions { valley_fraction: 0.0, ..Default::default() },
        SegmentationOptions { min_region_faces: 0, ..Default::default() },
        SegmentationOptions { rings: Some(0), ..Default::default() },
        SegmentationOptions { max_rings: 0, ..Default::default() },
        SegmentationOptions { noise_target: f64::NAN, ..Default::default() },
        SegmentationOptions {
            histogram: HistogramSpec { bins: 2, ..Default::default() },
            ..Default::default()
        },
    ];
    for options in invalid {
        let error = segment(&mesh, &topology, &options).unwrap_err();
        assert!(matches!(error, Error::InvalidParameter(_)), "{options:?}: {error}");
    }
    let short = vec![0.0; mesh.vertex_count() - 1];
    let error = segment_values(&mesh, &topology, &short, None, 1, &Default::default()).unwrap_err();
    assert!(matches!(error, Error::LengthMismatch { .. }));
}
