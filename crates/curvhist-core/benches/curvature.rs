//! Timing of the geometry stages on a ~1M-triangle irregular torus. Prints one JSON object;
//! each figure is the median of several runs, in seconds.
//!
//! Run: `cargo bench -p curvhist-core --bench curvature` (set RAYON_NUM_THREADS to vary threads).

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use curvhist_core::curvature::principal_curvatures;
use curvhist_core::normals::{face_normals, vertex_normals, NormalWeighting};
use curvhist_core::topology::Topology;

const RUNS: usize = 7;

/// Median wall time of `RUNS` calls of `work`.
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

fn main() {
    let surface = common::analytic::torus(
        10.0,
        3.0,
        1000,
        500,
        common::analytic::Tessellation::Irregular { seed: 1 },
    );
    let mesh = &surface.mesh;
    let topology = Topology::build(mesh);
    let normals = vertex_normals(mesh, &topology, NormalWeighting::Max);

    let mut fields = vec![
        format!("\"cpu\": \"{}\"", cpu_model()),
        format!("\"threads\": {}", rayon::current_num_threads()),
        format!("\"vertices\": {}", mesh.vertex_count()),
        format!("\"faces\": {}", mesh.face_count()),
        format!("\"runs_per_figure\": {RUNS}"),
        format!("\"topology_s\": {:.4}", median_seconds(|| Topology::build(mesh))),
        format!("\"face_normals_s\": {:.4}", median_seconds(|| face_normals(mesh))),
    ];
    for weighting in [NormalWeighting::Area, NormalWeighting::Angle, NormalWeighting::Max] {
        let seconds = median_seconds(|| vertex_normals(mesh, &topology, weighting));
        fields.push(format!(
            "\"vertex_normals_{}_s\": {seconds:.4}",
            format!("{weighting:?}").to_lowercase()
        ));
    }
    for rings in 1..=3 {
        let seconds =
            median_seconds(|| principal_curvatures(mesh, &topology, &normals, rings).unwrap());
        fields.push(format!("\"curvature_rings_{rings}_s\": {seconds:.4}"));
    }
    println!("{{\n  {}\n}}", fields.join(",\n  "));
}
