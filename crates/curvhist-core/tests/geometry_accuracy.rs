//! Measurements, not tight assertions: the error of the estimator per normal weighting, per
//! ring count, per sample weighting and per noise level. Run with
//! `cargo test -p curvhist-core --release --test geometry_accuracy -- --nocapture` to read
//! the tables. Errors are RMS (and max) over kmin and kmax at vertices at least 5 rings from
//! any boundary, in units of the reference curvature 1 / r.

#[path = "common/analytic.rs"]
mod analytic;

use analytic::{
    curvature_error, cylinder, interior_vertices, sphere, torus, AnalyticMesh, CurvatureError,
    Tessellation,
};
use curvhist_core::curvature::{principal_curvatures_weighted, SampleWeighting};
use curvhist_core::normals::{vertex_normals, NormalWeighting};
use curvhist_core::topology::Topology;

const WEIGHTINGS: [NormalWeighting; 3] = [
    NormalWeighting::Area,
    NormalWeighting::Angle,
    NormalWeighting::Max,
];
const SAMPLE_WEIGHTINGS: [SampleWeighting; 3] = [
    SampleWeighting::Uniform,
    SampleWeighting::InverseDistance,
    SampleWeighting::InverseSquaredDistance,
];

fn error_of(
    surface: &AnalyticMesh,
    normal_weighting: NormalWeighting,
    rings: usize,
    sample_weighting: SampleWeighting,
    reference: f64,
) -> CurvatureError {
    let topology = Topology::build(&surface.mesh);
    let normals = vertex_normals(&surface.mesh, &topology, normal_weighting);
    let estimate =
        principal_curvatures_weighted(&surface.mesh, &topology, &normals, rings, sample_weighting)
            .unwrap();
    curvature_error(
        &estimate,
        surface,
        &interior_vertices(&topology, 5),
        reference,
    )
}

fn irregular(seed: u64) -> Tessellation {
    Tessellation::Irregular { seed }
}

/// (name, mesh, reference curvature) for the irregular test surfaces.
fn irregular_surfaces(seed: u64) -> Vec<(&'static str, AnalyticMesh, f64)> {
    vec![
        ("sphere r=10", sphere(10.0, 40, irregular(seed)), 0.1),
        (
            "cylinder r=5",
            cylinder(5.0, 30.0, 96, 90, irregular(seed)),
            0.2,
        ),
        (
            "torus R=10 r=3",
            torus(10.0, 3.0, 200, 60, irregular(seed)),
            1.0 / 3.0,
        ),
    ]
}

#[test]
fn normal_weighting_accuracy_on_irregular_meshes() {
    println!("\nnormal weighting, one ring, irregular meshes: RMS (max) error / (1/r)");
    let mut rms_by_weighting = [0.0; 3];
    for (name, surface, reference) in irregular_surfaces(11) {
        let mut line = format!("{name:>16}");
        for (i, weighting) in WEIGHTINGS.into_iter().enumerate() {
            let error = error_of(&surface, weighting, 1, SampleWeighting::Uniform, reference);
            line += &format!("  {weighting:?}: {:.4} ({:.3})", error.rms, error.max);
            rms_by_weighting[i] += error.rms;
        }
        println!("{line}");
    }
    // Max (1999) is exact on the sphere and must not be the worst overall.
    assert!(rms_by_weighting[2] <= rms_by_weighting[0].max(rms_by_weighting[1]));
}

#[test]
fn sample_weighting_and_rings_on_clean_irregular_meshes() {
    println!("\nrings x sample weighting, Max normals, irregular, no noise: RMS error / (1/r)");
    for (name, surface, reference) in irregular_surfaces(12) {
        for sample_weighting in SAMPLE_WEIGHTINGS {
            let line: String = (1..=4)
                .map(|rings| {
                    let e = error_of(
                        &surface,
                        NormalWeighting::Max,
                        rings,
                        sample_weighting,
                        reference,
                    );
                    format!("  rings {rings}: {:.4}", e.rms)
                })
                .collect();
            println!("{name:>16} {sample_weighting:>22?}{line}");
        }
    }
}

#[test]
fn noise_rings_and_sample_weighting() {
    println!("\nnormal noise (sigma x mean edge), Max normals, irregular: RMS (max) error / (1/r)");
    let surfaces = [
        ("sphere r=10", sphere(10.0, 40, irregular(13)), 0.1),
        (
            "cylinder r=5",
            cylinder(5.0, 30.0, 96, 90, irregular(13)),
            0.2,
        ),
    ];
    for (name, clean, reference) in surfaces {
        for sigma in [0.05, 0.15, 0.3] {
            let noisy = clean.with_normal_noise(sigma, 99);
            for sample_weighting in SAMPLE_WEIGHTINGS {
                let errors: Vec<CurvatureError> = (1..=4)
                    .map(|rings| {
                        error_of(
                            &noisy,
                            NormalWeighting::Max,
                            rings,
                            sample_weighting,
                            reference,
                        )
                    })
                    .collect();
                let line: String = errors
                    .iter()
                    .enumerate()
                    .map(|(r, e)| format!("  rings {}: {:.3} ({:.2})", r + 1, e.rms, e.max))
                    .collect();
                println!("{name:>13} sigma {sigma:.2} {sample_weighting:>22?}{line}");
                // Wider rings average the noise out.
                assert!(errors[3].rms < errors[0].rms, "{name} sigma {sigma}");
            }
        }
    }
}
