//! Timing of `repair` on a soup of about one million triangles (a torus exploded as binary STL
//! would give it, every fifth face flipped). Prints one JSON object.
//!
//! The phases are not public, so they are timed by difference of option sets:
//! weld = (weld, no orient, on soup) - (no weld, no orient, on welded mesh);
//! orient = (no weld, orient, on welded mesh) - (no weld, no orient, on welded mesh).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use curvhist_core::repair::{repair, RepairOptions};
use curvhist_core::{Mesh, Vec3};

use common::repair::torus_parts;
use common::rng::Rng;

const RINGS: u32 = 708;
const SEGMENTS: u32 = 708;
const RUNS: usize = 5;

/// Every face with its own three vertices; every fifth face flipped. With `shuffled`, faces
/// come in a pseudo-random order (no locality at all: the worst case for welding).
fn soup(vertices: &[Vec3], faces: &[[u32; 3]], shuffled: bool) -> Mesh {
    let mut order: Vec<usize> = (0..faces.len()).collect();
    if shuffled {
        Rng::new(0x9e37_79b9_7f4a_7c15).shuffle(&mut order);
    }
    let soup_vertices = order
        .iter()
        .flat_map(|&f| {
            let [a, b, c] = faces[f];
            let corners = if f % 5 == 0 { [a, c, b] } else { [a, b, c] };
            corners.map(|v| vertices[v as usize])
        })
        .collect();
    let soup_faces = (0..faces.len() as u32).map(|f| [3 * f, 3 * f + 1, 3 * f + 2]).collect();
    Mesh::new(soup_vertices, soup_faces).expect("valid soup")
}

/// Median wall time in seconds of `RUNS` repairs of fresh copies of `mesh`.
fn median_seconds(mesh: &Mesh, options: RepairOptions) -> f64 {
    let mut times: Vec<f64> = (0..RUNS)
        .map(|_| {
            let input = mesh.clone();
            let start = Instant::now();
            black_box(repair(input, options).expect("repairable"));
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[RUNS / 2]
}

fn main() {
    let (vertices, faces) = torus_parts(RINGS, SEGMENTS);
    let ordered_soup = soup(&vertices, &faces, false);
    let shuffled_soup = soup(&vertices, &faces, true);
    let welded = repair(
        ordered_soup.clone(),
        RepairOptions { weld: true, orient: false, ..Default::default() },
    )
    .expect("repairable")
    .mesh;
    let option = |weld, orient| RepairOptions { weld, orient, ..Default::default() };

    let full = median_seconds(&ordered_soup, option(true, true));
    let weld_and_cleanup = median_seconds(&ordered_soup, option(true, false));
    let weld_and_cleanup_shuffled = median_seconds(&shuffled_soup, option(true, false));
    let cleanup = median_seconds(&welded, option(false, false));
    let cleanup_and_orient = median_seconds(&welded, option(false, true));

    println!("{{");
    println!("  \"bench\": \"repair\",");
    println!("  \"threads\": {},", rayon::current_num_threads());
    println!("  \"triangles\": {},", faces.len());
    println!("  \"soup_vertices\": {},", ordered_soup.vertex_count());
    println!("  \"welded_vertices\": {},", welded.vertex_count());
    println!("  \"runs_per_figure\": {RUNS},");
    println!("  \"seconds_median\": {{");
    println!("    \"full_repair_on_soup\": {full:.4},");
    println!("    \"weld_and_cleanup_on_soup\": {weld_and_cleanup:.4},");
    println!("    \"weld_and_cleanup_on_shuffled_soup\": {weld_and_cleanup_shuffled:.4},");
    println!("    \"cleanup_on_welded\": {cleanup:.4},");
    println!("    \"cleanup_and_orient_on_welded\": {cleanup_and_orient:.4},");
    println!("    \"weld_estimate\": {:.4},", weld_and_cleanup - cleanup);
    println!("    \"weld_estimate_shuffled\": {:.4},", weld_and_cleanup_shuffled - cleanup);
    println!("    \"orient_estimate\": {:.4}", cleanup_and_orient - cleanup);
    println!("  }}");
    println!("}}");
}
