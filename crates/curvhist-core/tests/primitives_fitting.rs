//! Fitting, type detection, tolerances and quality against geometry whose answer is known.

use std::f64::consts::{FRAC_PI_6, TAU};

use curvhist_core::curvature::{self, CurvatureOptions};
use curvhist_core::fitting::{
    init_cone, init_cylinder, init_plane, init_sphere, init_torus, refine, FitOptions,
    PrimitiveType, Shape,
};
use curvhist_core::histogram::{kde, HistogramSpec};
use curvhist_core::mixture::{Component, Mixture};
use curvhist_core::primitives::{
    detect, detect_shapes, plane_zero_tolerance, sphere_interval, CurvatureView, PrimitiveOptions,
    RegionPrimitive,
};
use curvhist_core::quality::{mixture_quality, verdict, Verdict};
use curvhist_core::topology::Topology;
use curvhist_core::{Mesh, Vec3};

/// Points and outward normals of a surface of revolution about z sampled on a grid:
/// `profile(t) -> (radius, height, normal_r, normal_z)`.
fn revolution(
    profile: impl Fn(f64) -> (f64, f64, f64, f64),
    nu: usize,
    nv: usize,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut points = Vec::new();
    let mut normals = Vec::new();
    for i in 0..nu {
        let phi = TAU * i as f64 / nu as f64 + 0.1;
        for j in 0..=nv {
            let (r, z, nr, nz) = profile(j as f64 / nv as f64);
            points.push([r * phi.cos(), r * phi.sin(), z]);
            normals.push([nr * phi.cos(), nr * phi.sin(), nz]);
        }
    }
    (points, normals)
}

fn refined(start: Shape, points: &[Vec3]) -> Shape {
    refine(start, points, 30.0, &FitOptions::default()).expect("fit").shape
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

fn parallel(a: Vec3, b: Vec3) -> f64 {
    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs()
}

#[test]
fn plane_and_sphere_exact() {
    let points: Vec<Vec3> =
        (0..200).map(|i| [(i % 20) as f64, (i / 20) as f64, 0.3 * (i % 20) as f64 + 2.0]).collect();
    let Shape::Plane { normal, offset } = refined(init_plane(&points).unwrap(), &points) else {
        panic!()
    };
    let n = 1.0 / (1.0f64 + 0.09).sqrt();
    assert!(parallel(normal, [-0.3 * n, 0.0, n]) > 1.0 - 1e-12);
    assert!(close(offset.abs(), 2.0 * n, 1e-10));

    let (points, _) = revolution(
        |t| {
            let theta = 0.2 + 2.5 * t;
            (7.0 * theta.sin(), 7.0 * theta.cos() + 1.0, theta.sin(), theta.cos())
        },
        30,
        20,
    );
    let Shape::Sphere { center, radius } = refined(init_sphere(&points).unwrap(), &points) else {
        panic!()
    };
    assert!(close(radius, 7.0, 1e-9));
    assert!((center[2] - 1.0).abs() < 1e-9 && center[0].abs() < 1e-9);
}

#[test]
fn cylinder_cone_torus_exact() {
    let (points, normals) = revolution(|t| (4.0, 10.0 * t, 1.0, 0.0), 40, 20);
    let starts = init_cylinder(&points, &normals, None);
    let Shape::Cylinder { axis, radius, .. } = refined(starts[0], &points) else { panic!() };
    assert!(close(radius, 4.0, 1e-9) && parallel(axis, [0.0, 0.0, 1.0]) > 1.0 - 1e-12);

    let half = FRAC_PI_6;
    let (points, normals) = revolution(
        |t| {
            let h = 3.0 + 8.0 * t;
            (h * half.tan(), h, half.cos(), -half.sin())
        },
        40,
        20,
    );
    let start = init_cone(&points, &normals).unwrap();
    let shape = refined(start, &points).canonical([0.0, 0.0, 7.0], [1.0, 0.0, 0.0]);
    let Shape::Cone { apex, axis, half_angle } = shape else { panic!() };
    assert!(close(half_angle, half, 1e-9));
    assert!(apex.iter().all(|c| c.abs() < 1e-8));
    assert!(axis[2] > 1.0 - 1e-12);

    let (points, normals) = revolution(
        |t| {
            let theta = TAU * t * 0.999;
            (9.0 + 2.0 * theta.cos(), 2.0 * theta.sin(), theta.cos(), theta.sin())
        },
        60,
        24,
    );
    let Shape::Torus { major_radius, minor_radius, axis, .. } =
        refined(init_torus(&points, &normals, 0.5).unwrap(), &points)
    else {
        panic!()
    };
    assert!(close(major_radius, 9.0, 1e-9) && close(minor_radius, 2.0, 1e-9));
    assert!(parallel(axis, [0.0, 0.0, 1.0]) > 1.0 - 1e-12);
}

/// A closed grid mesh of a cylinder with random normal noise; returns the mesh.
fn noisy_cylinder(sigma: f64, seed: u64) -> Mesh {
    let (nu, nv, r, h) = (48usize, 40usize, 5.0, 20.0);
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut gaussian = || {
        let mut u = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (a, b) = (1.0 - u(), u());
        (-2.0 * a.ln()).sqrt() * (TAU * b).cos()
    };
    let mut vertices = Vec::new();
    for i in 0..nu {
        let phi = TAU * i as f64 / nu as f64;
        for j in 0..=nv {
            let rr = r + sigma * gaussian();
            vertices.push([rr * phi.cos(), rr * phi.sin(), h * j as f64 / nv as f64]);
        }
    }
    let index = |i: usize, j: usize| ((i % nu) * (nv + 1) + j) as u32;
    let mut faces = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            faces.push([index(i, j), index(i + 1, j), index(i + 1, j + 1)]);
            faces.push([index(i, j), index(i + 1, j + 1), index(i, j + 1)]);
        }
    }
    Mesh::new(vertices, faces).unwrap()
}

/// The noisy cylinder at 0.1 mean edges of noise (seed `seed`), its topology and curvature.
fn noisy_cylinder_curvature(seed: u64, rings: usize) -> (Mesh, Topology, curvature::Curvature) {
    let e = Topology::build(&noisy_cylinder(0.0, seed)).mean_edge_length;
    let mesh = noisy_cylinder(0.1 * e, seed);
    let topology = Topology::build(&mesh);
    let options = CurvatureOptions { rings, ..Default::default() };
    let c = curvature::compute(&mesh, &topology, &options).unwrap();
    (mesh, topology, c)
}

#[test]
fn detect_cylinder_under_noise_statistically() {
    // 10 seeds at noise 0.1 mean edge: at least 8 give a cylinder with radius within 1 %.
    let mut good = 0;
    for seed in 0..10 {
        let (mesh, topology, c) = noisy_cylinder_curvature(seed, 3);
        let view = CurvatureView::of(&c, 3);
        let labels = vec![0i64; mesh.face_count()];
        let found = detect(&mesh, &topology, &view, &labels, &PrimitiveOptions::default()).unwrap();
        if let (PrimitiveType::Cylinder, Some(Shape::Cylinder { radius, .. })) =
            (found[0].kind, found[0].shape)
        {
            if (radius - 5.0).abs() < 0.05 {
                good += 1;
            }
        }
    }
    assert!(good >= 8, "{good} of 10");
}

#[test]
fn degenerate_regions_are_other() {
    let mesh = noisy_cylinder(0.0, 1);
    let topology = Topology::build(&mesh);
    let c = curvature::compute(&mesh, &topology, &CurvatureOptions::default()).unwrap();
    let view = CurvatureView::of(&c, 1);
    let mut labels = vec![0i64; mesh.face_count()];
    labels[..4].iter_mut().for_each(|l| *l = 9);
    labels[4] = -1;
    let options = PrimitiveOptions { min_faces: 6, ..PrimitiveOptions::default() };
    let found = detect(&mesh, &topology, &view, &labels, &options).unwrap();
    let tiny = found.iter().find(|r| r.label == 9).unwrap();
    assert_eq!(tiny.kind, PrimitiveType::Other);
    assert!(tiny.type_reason.contains("degenerate"));
    assert_eq!(found.len(), 2);
    let wrong = detect(&mesh, &topology, &view, &labels[1..], &PrimitiveOptions::default());
    assert!(wrong.is_err());
}

#[test]
fn tolerances_of_equations_7_to_9_on_constructed_histograms() {
    // Curvature values drawn as two Gaussians; the KDE histogram std is sqrt(s^2 + h^2).
    let spec = HistogramSpec::default();
    let sample = |mean: f64, std: f64| -> Vec<f64> {
        (1..4000)
            .map(|i| {
                let p = i as f64 / 4000.0;
                // inverse normal by a rational approximation (enough for a test)
                let t = (-2.0 * (if p < 0.5 { p } else { 1.0 - p }).ln()).sqrt();
                let z = t
                    - (2.515517 + 0.802853 * t + 0.010328 * t * t)
                        / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t);
                mean + std * if p < 0.5 { -z } else { z }
            })
            .collect()
    };
    let moments = |v: &[f64]| {
        let m = curvhist_core::analysis::moments(&kde(v, &spec).unwrap());
        (m.mean, m.std)
    };
    let (mu_min, s_min) = moments(&sample(-0.01, 0.02));
    let (mu_max, s_max) = moments(&sample(0.01, 0.03));
    assert!((s_min - (0.02f64.powi(2) + 0.01f64.powi(2)).sqrt()).abs() < 1e-3);
    assert!((plane_zero_tolerance(s_min, s_max) - 0.5 * (s_min + s_max)).abs() < 1e-15);
    let [lo, hi] = sphere_interval(mu_min, s_min, mu_max, s_max);
    assert!((lo - (mu_min - s_min)).abs() < 1e-12, "lower bound from kmin");
    assert!((hi - (mu_max + s_max)).abs() < 1e-12, "upper bound from kmax");
}

#[test]
fn quality_verdict_bands_and_sharp_components() {
    let h = 0.01;
    assert_eq!(verdict(0.0199, h), Verdict::Good);
    assert_eq!(verdict(0.02, h), Verdict::Middle);
    assert_eq!(verdict(0.0299, h), Verdict::Middle);
    assert_eq!(verdict(0.03, h), Verdict::Bad);
    assert_eq!(verdict(f64::NAN, h), Verdict::Unknown);
    let mixture = Mixture {
        components: vec![
            Component { weight: 0.5, mean: 0.0, std: 0.02 },
            Component { weight: 0.4, mean: 0.2, std: 0.03 },
            Component { weight: 0.1, mean: 0.5, std: 0.005 },
        ],
        iterations: 1,
        converged: true,
        log_likelihood: 0.0,
    };
    let q = mixture_quality(&mixture, 0.5);
    assert_eq!(q.outlier, vec![false, false, true]);
    assert!((q.mean - 0.055 / 3.0).abs() < 1e-12);
    assert!((q.weighted_mean - (0.01 + 0.012 + 0.0005)).abs() < 1e-12);
    assert!((q.weighted_mean_without_outliers - 0.022 / 0.9).abs() < 1e-12);
}

#[test]
fn detection_is_deterministic_whatever_the_thread_count() {
    // A noisy cylinder cut into 12 sector regions and a cap-free band: many regions fitted in
    // parallel must give the same primitives (bit for bit) on 1, 2 and 3 threads.
    let (mesh, topology, c) = noisy_cylinder_curvature(7, 2);
    let view = CurvatureView::of(&c, 2);
    let labels: Vec<i64> = mesh
        .faces()
        .iter()
        .map(|f| {
            let p = mesh.vertices()[f[0] as usize];
            ((p[1].atan2(p[0]) + std::f64::consts::PI) / TAU * 12.0).floor() as i64
        })
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let found = pool
            .install(|| detect(&mesh, &topology, &view, &labels, &PrimitiveOptions::default()))
            .unwrap();
        // Debug text: NaN fields compare equal, every other field bit for bit (shortest repr).
        format!("{found:?}")
    };
    let one = run(1);
    assert!(one.matches("label:").count() >= 12, "{one}");
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    // The shapes-only path gives the same shapes bit for bit, except where the test against
    // the mesh's measured noise (`detect` only) passed a simpler type: on this mesh the
    // narrowest sectors (one and three quads wide), which a plane explains within the noise.
    let options = PrimitiveOptions::default();
    let full = detect(&mesh, &topology, &view, &labels, &options).unwrap();
    let shapes = detect_shapes(&mesh, &topology, &view, &labels, &options).unwrap();
    let by_noise = |p: &RegionPrimitive| p.type_reason.contains("within the measured noise");
    let compared: Vec<usize> = (0..full.len()).filter(|&i| !by_noise(&full[i])).collect();
    assert!(compared.len() >= 10, "{full:?}");
    let full: Vec<(i64, Option<Shape>)> =
        compared.iter().map(|&i| (full[i].label, full[i].shape)).collect();
    let shapes: Vec<(i64, Option<Shape>)> = compared.iter().map(|&i| shapes[i]).collect();
    assert!(full.iter().all(|(_, s)| s.is_some()));
    assert_eq!(format!("{full:?}"), format!("{shapes:?}"));
}

#[test]
fn scanned_torus_starts_find_the_tube_without_a_curvature() {
    // Points and outward normals of a narrow torus zone (major 13, tube 0.25, 45 degrees of
    // the tube over 10 degrees of the ring): the best scanned start's tube is within one scan
    // step (33%) of the truth, and it is a torus start at all.
    let (major, minor) = (13.0f64, 0.25f64);
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    for i in 0..5 {
        let phi = (i as f64 - 2.0) * 11.25f64.to_radians();
        for j in 0..40 {
            let theta = 10f64.to_radians() * j as f64 / 39.0;
            let n = [phi.cos() * theta.cos(), phi.cos() * theta.sin(), phi.sin()];
            let rho = major + minor * phi.cos();
            points.push([rho * theta.cos(), rho * theta.sin(), minor * phi.sin()]);
            normals.push(n);
        }
    }
    let starts = curvhist_core::fitting::scan_torus(&points, &points, &normals, (0.01, 100.0), 1);
    let Some(Shape::Torus { minor_radius, major_radius, .. }) = starts.first().copied() else {
        panic!("no torus start: {starts:?}");
    };
    assert!((minor_radius / minor).ln().abs() < 1.33f64.ln(), "tube {minor_radius}");
    assert!((major_radius - major).abs() < 0.2 * major, "ring {major_radius}");
}
