//! Timing of the segmentation on boxes of about 100K, 1M and 3.4M triangles, vertices moved
//! along their normals by deterministic noise of 0.05 mean edge (so the scale choice picks two
//! rings, as on a scan). Prints one JSON object; each figure is the median of several runs.
//!
//! Run: `cargo bench -p curvhist-core --bench segmentation` (set RAYON_NUM_THREADS to vary
//! threads).

#[path = "../tests/segmentation_support/mod.rs"]
mod segmentation_support;

use std::time::Instant;

use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::normals::{vertex_normals, NormalWeighting};
use curvhist_core::segmentation::{segment, segment_values, SegmentationOptions};
use curvhist_core::topology::Topology;
use curvhist_core::Mesh;

const RUNS: usize = 3;

fn median_seconds<T>(mut work: impl FnMut() -> T) -> f64 {
    let mut times: Vec<f64> = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(work());
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[RUNS / 2]
}

fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info.lines().find_map(|l| l.strip_prefix("model name")).unwrap_or(": unknown");
    model.trim_start_matches([' ', '\t', ':']).replace('"', "'")
}

/// A box of about `triangles` faces with normal noise of `noise` mean edges.
fn noisy_box(triangles: usize, noise: f64) -> Mesh {
    // Sides n, 0.8 n, 0.6 n: 2 (0.8 + 0.48 + 0.6) n^2 = 3.76 n^2 quads, 7.52 n^2 triangles.
    let n = ((triangles as f64 / 7.52).sqrt()).round() as usize;
    let (mesh, _) = segmentation_support::grid_box([n, n * 4 / 5, n * 3 / 5], 1.0);
    let topology = Topology::build(&mesh);
    let normals = vertex_normals(&mesh, &topology, NormalWeighting::Area);
    let mut state = 7u64;
    let mut uniform = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let vertices = mesh
        .vertices()
        .iter()
        .zip(&normals)
        .map(|(p, n)| {
            let (a, b) = (uniform(), uniform());
            let g = noise * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
            [p[0] + g * n[0], p[1] + g * n[1], p[2] + g * n[2]]
        })
        .collect();
    Mesh::new(vertices, mesh.faces().to_vec()).unwrap()
}

fn main() {
    let mut rows = Vec::new();
    for target in [100_000, 1_000_000, 3_400_000] {
        let mesh = noisy_box(target, 0.05);
        let topology = Topology::build(&mesh);
        let options = SegmentationOptions::default();
        let result = segment(&mesh, &topology, &options).unwrap();
        let rings = result.rings;
        let curvature_options = CurvatureOptions { rings, ..Default::default() };
        let curv = curvature::compute(&mesh, &topology, &curvature_options).unwrap();
        let mean_edge = topology.mean_edge_length;
        let values = options.curvature.values(&curv, mean_edge);
        let secondary = options.curvature.secondary_values(&curv, mean_edge);
        rows.push(format!(
            "{{\"triangles\": {}, \"vertices\": {}, \"rings_chosen\": {}, \"regions\": {}, \
             \"topology_s\": {:.4}, \"segment_total_s\": {:.4}, \"curvature_one_ring_s\": {:.4}, \
             \"curvature_chosen_rings_s\": {:.4}, \"segment_values_s\": {:.4}}}",
            mesh.face_count(),
            mesh.vertex_count(),
            rings,
            result.regions.len(),
            median_seconds(|| Topology::build(&mesh)),
            median_seconds(|| segment(&mesh, &topology, &options).unwrap()),
            median_seconds(|| curvature::compute(&mesh, &topology, &Default::default()).unwrap()),
            median_seconds(|| curvature::compute(&mesh, &topology, &curvature_options).unwrap()),
            median_seconds(|| {
                segment_values(&mesh, &topology, &values, secondary.as_deref(), rings, &options)
                    .unwrap()
            }),
        ));
    }
    println!(
        "{{\"cpu\": \"{}\", \"threads\": {}, \"runs_per_figure\": {RUNS}, \"mesh\": \"box, normal \
         noise 0.05 mean edge\", \"rows\": [\n  {}\n]}}",
        cpu_model(),
        rayon::current_num_threads(),
        rows.join(",\n  ")
    );
}
