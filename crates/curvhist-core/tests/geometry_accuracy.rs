//! Measurements, with only loose assertions: the error of the estimator per normal weighting,
//! per ring count, per sample weighting and per noise level. Read the tables with
//! `cargo test -p curvhist-core --release --test geometry_accuracy -- --nocapture --test-threads=1`.
//!
//! Errors are over kmin and kmax at vertices more than 5 rings from any boundary, in units of
//! the reference curvature 1 / r (r = the sphere or cylinder radius, the torus tube radius).

mod common;

use common::analytic::{
    curvature_error, cylinder, interior_vertices, sphere, torus, AnalyticMesh, CurvatureError,
    Tessellation,
};
use curvhist_core::curvature::{principal_curvatures_weighted, SampleWeighting};
use curvhist_core::normals::{vertex_normals, NormalWeighting};
use curvhist_core::topology::Topology;

const NORMAL_WEIGHTINGS: [NormalWeighting; 3] =
    [NormalWeighting::Area, NormalWeighting::Angle, NormalWeighting::Max];
const SAMPLE_WEIGHTINGS: [SampleWeighting; 3] = [
    SampleWeighting::Uniform,
    SampleWeighting::InverseDistance,
    SampleWeighting::InverseSquaredDistance,
];
const SEEDS: [u64; 3] = [11, 12, 13];

struct TestSurface {
    name: &'static str,
    mesh: AnalyticMesh,
    reference_curvature: f64,
}

fn sphere_r10(tessellation: Tessellation) -> TestSurface {
    let resolution = if tessellation == Tessellation::Uniform { 5 } else { 40 };
    TestSurface {
        name: "sphere r=10",
        mesh: sphere(10.0, resolution, tessellation),
        reference_curvature: 0.1,
    }
}

fn cylinder_r5(tessellation: Tessellation) -> TestSurface {
    TestSurface {
        name: "cylinder r=5",
        mesh: cylinder(5.0, 30.0, 96, 90, tessellation),
        reference_curvature: 0.2,
    }
}

fn torus_r10_r3(tessellation: Tessellation) -> TestSurface {
    TestSurface {
        name: "torus R=10 r=3",
        mesh: torus(10.0, 3.0, 200, 60, tessellation),
        reference_curvature: 1.0 / 3.0,
    }
}

fn error_of(
    surface: &TestSurface,
    normal_weighting: NormalWeighting,
    rings: usize,
    sample_weighting: SampleWeighting,
) -> CurvatureError {
    let mesh = &surface.mesh.mesh;
    let topology = Topology::build(mesh);
    let normals = vertex_normals(mesh, &topology, normal_weighting);
    let estimate =
        principal_curvatures_weighted(mesh, &topology, &normals, rings, sample_weighting).unwrap();
    let interior = interior_vertices(&topology, 5);
    curvature_error(&estimate, &surface.mesh, &interior, surface.reference_curvature)
}

/// Mean of the RMS and of the median errors over the irregular seeds.
fn mean_over_seeds(
    build: fn(Tessellation) -> TestSurface,
    measure: impl Fn(&TestSurface) -> CurvatureError,
) -> (f64, f64) {
    let errors: Vec<CurvatureError> =
        SEEDS.iter().map(|&seed| measure(&build(Tessellation::Irregular { seed }))).collect();
    let mean =
        |f: fn(&CurvatureError) -> f64| errors.iter().map(f).sum::<f64>() / SEEDS.len() as f64;
    (mean(|e| e.rms), mean(|e| e.median))
}

#[test]
fn normal_weighting_accuracy() {
    println!("\none ring, uniform sample weights: RMS / median error, uniform mesh | irregular (mean of {} seeds)", SEEDS.len());
    let mut irregular_rms = [0.0; 3];
    for build in [sphere_r10, cylinder_r5, torus_r10_r3] {
        let name = build(Tessellation::Uniform).name;
        for (i, weighting) in NORMAL_WEIGHTINGS.into_iter().enumerate() {
            let uniform =
                error_of(&build(Tessellation::Uniform), weighting, 1, SampleWeighting::Uniform);
            let (rms, median) =
                mean_over_seeds(build, |s| error_of(s, weighting, 1, SampleWeighting::Uniform));
            println!(
                "{name:>15} {:>6}: {:.4} / {:.4} | {rms:.4} / {median:.4}",
                format!("{weighting:?}"),
                uniform.rms,
                uniform.median
            );
            irregular_rms[i] += rms;
        }
    }
    // Max (1999) is exact on spheres; it must also be the best overall on irregular meshes.
    assert!(irregular_rms[2] < irregular_rms[0] && irregular_rms[2] < irregular_rms[1]);
}

#[test]
fn rings_and_sample_weighting_without_noise() {
    println!(
        "\nMax normals, irregular, no noise: RMS error by rings (mean of {} seeds)",
        SEEDS.len()
    );
    for build in [sphere_r10, cylinder_r5, torus_r10_r3] {
        let name = build(Tessellation::Uniform).name;
        for sample_weighting in SAMPLE_WEIGHTINGS {
            let line: String = (1..=4)
                .map(|rings| {
                    let (rms, _) = mean_over_seeds(build, |s| {
                        error_of(s, NormalWeighting::Max, rings, sample_weighting)
                    });
                    format!("  {rings}: {rms:.4}")
                })
                .collect();
            println!("{name:>15} {:>22}{line}", format!("{sample_weighting:?}"));
        }
    }
}

#[test]
fn noise_rings_and_sample_weighting() {
    println!(
        "\nnormal noise sigma (x mean edge), Max normals, irregular: RMS (median) error by rings"
    );
    for build in [sphere_r10, cylinder_r5] {
        let clean = build(Tessellation::Irregular { seed: 21 });
        for sigma in [0.05, 0.15, 0.3] {
            let noisy = TestSurface { mesh: clean.mesh.with_normal_noise(sigma, 99), ..clean };
            for sample_weighting in SAMPLE_WEIGHTINGS {
                let errors: Vec<CurvatureError> = (1..=4)
                    .map(|rings| error_of(&noisy, NormalWeighting::Max, rings, sample_weighting))
                    .collect();
                let line: String = errors
                    .iter()
                    .enumerate()
                    .map(|(r, e)| format!("  {}: {:.3} ({:.3})", r + 1, e.rms, e.median))
                    .collect();
                println!(
                    "{:>13} {sigma:.2} {:>22}{line}",
                    clean.name,
                    format!("{sample_weighting:?}")
                );
                // Wider rings average the noise out.
                assert!(errors[3].rms < errors[0].rms, "{} sigma {sigma}", clean.name);
            }
        }
    }
}

#[test]
fn noise_and_normal_weighting() {
    println!("\nnormal noise sigma (x mean edge), uniform sample weights, irregular: RMS (median) error by rings");
    for build in [sphere_r10, cylinder_r5, torus_r10_r3] {
        let clean = build(Tessellation::Irregular { seed: 22 });
        for sigma in [0.01, 0.02, 0.05, 0.15] {
            let noisy = TestSurface { mesh: clean.mesh.with_normal_noise(sigma, 98), ..clean };
            for weighting in NORMAL_WEIGHTINGS {
                let line: String = (1..=4)
                    .map(|rings| {
                        let e = error_of(&noisy, weighting, rings, SampleWeighting::Uniform);
                        format!("  {rings}: {:.3} ({:.3})", e.rms, e.median)
                    })
                    .collect();
                println!("{:>15} {sigma:.2} {:>6}{line}", noisy.name, format!("{weighting:?}"));
            }
        }
    }
}
