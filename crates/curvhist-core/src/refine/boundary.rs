//! Boundary refinement: faces along region borders go to the neighbouring primitive that
//! explains them best, with a Potts smoothness term along the face graph.
//!
//! Energy of face f taking label l (PEARL's data + smoothness, Isack and Boykov 2012, without
//! label costs since the labels are fixed here):
//!
//! `E(f, l) = min((d / s_d)^2, C) + min((a / s_a)^2, C) + lambda x #{g ~ f : label(g) != l}`
//!
//! d = distance of the face centroid to l's primitive, a = angle between the face normal and
//! the primitive's normal there; s_d and s_a are their measured scales for label l: the RMS
//! of d and a over l's own faces, at least the mesh's (count-weighted median of those RMS over
//! the regions, floored by the tessellation: `floor` for d, `4 floor / e` for a, half the
//! median facet angle); C =
//! `CLIP_SIGMAS^2` truncates both terms (outliers cost alike under every label).
//!
//! Minimised by iterated conditional modes: sweeps in ascending face order over the faces with
//! a neighbour of another label, each face taking its lowest-energy label among its own and
//! its neighbours' (ties keep the current label, then the smaller label). Sequential, so the
//! result does not depend on the thread count. Faces of failing ("other") regions never move
//! and no face moves into one: a free form cannot be eaten by the primitives around it.

use rayon::prelude::*;

use super::verify::{weighted_median, NoiseModel, CLIP_SIGMAS};
use super::{Context, FittedRegion};
use crate::fitting::Prepared;
use crate::vec3::{dot, normalized};
use crate::Vec3;

/// Measured scales of the data term.
#[derive(Debug, Clone, Copy)]
pub struct FaceScales {
    pub distance: f64,
    pub angle: f64,
}

struct Faces {
    centroids: Vec<Vec3>,
}

/// Relabel border faces in place; returns the number of faces whose final label differs.
pub fn relabel(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &[FittedRegion],
    face_label: &mut [u32],
) -> usize {
    let shapes: Vec<Option<Prepared>> = regions
        .iter()
        .map(|r| if r.movable() { r.shape.map(|s| s.prepared()) } else { None })
        .collect();
    let faces = Faces { centroids: centroids(ctx) };
    let scales = face_scales(ctx, noise, regions, &shapes, &faces);
    let before = face_label.to_vec();
    let lambda = ctx.options.smoothness;
    let data = |f: usize, l: u32| -> f64 {
        let shape = shapes[l as usize].as_ref().expect("candidate labels have a shape");
        data_cost(ctx, shape, faces.centroids[f], ctx.face_normals[f], &scales[l as usize])
    };
    let mut active: Vec<u32> = (0..face_label.len() as u32)
        .into_par_iter()
        .filter(|&f| on_border(ctx, face_label, f as usize))
        .collect();
    for _sweep in 0..ctx.options.sweeps {
        let mut changed: Vec<u32> = Vec::new();
        for &f in &active {
            let f = f as usize;
            let own = face_label[f];
            if shapes[own as usize].is_none() {
                continue;
            }
            let row = ctx.topology.face_neighbors.row(f);
            let mut candidates: Vec<u32> = row.iter().map(|&g| face_label[g as usize]).collect();
            candidates.retain(|&l| l != own && shapes[l as usize].is_some());
            if candidates.is_empty() {
                continue;
            }
            candidates.sort_unstable();
            candidates.dedup();
            let potts = |l: u32| row.iter().filter(|&&g| face_label[g as usize] != l).count();
            let energy = |l: u32| data(f, l) + lambda * potts(l) as f64;
            let mut best = (energy(own), own);
            for l in candidates {
                let e = energy(l);
                if e < best.0 - 1e-12 {
                    best = (e, l);
                }
            }
            if best.1 != own {
                face_label[f] = best.1;
                changed.push(f as u32);
            }
        }
        if changed.is_empty() {
            break;
        }
        active = changed
            .iter()
            .flat_map(|&f| {
                std::iter::once(f)
                    .chain(ctx.topology.face_neighbors.row(f as usize).iter().copied())
            })
            .collect();
        active.sort_unstable();
        active.dedup();
    }
    before.iter().zip(face_label.iter()).filter(|(a, b)| a != b).count()
}

fn on_border(ctx: &Context<'_>, face_label: &[u32], f: usize) -> bool {
    ctx.topology.face_neighbors.row(f).iter().any(|&g| face_label[g as usize] != face_label[f])
}

fn centroids(ctx: &Context<'_>) -> Vec<Vec3> {
    let v = ctx.mesh.vertices();
    ctx.mesh
        .faces()
        .par_iter()
        .map(|&[a, b, c]| {
            let [p, q, r] = [a, b, c].map(|i| v[i as usize]);
            [0, 1, 2].map(|k| (p[k] + q[k] + r[k]) / 3.0)
        })
        .collect()
}

/// Unit normal of the primitive at `p` (central differences of the distance), or `None`.
pub(super) fn shape_normal(shape: &Prepared, p: Vec3, step: f64) -> Option<Vec3> {
    let mut g = [0.0; 3];
    for k in 0..3 {
        let (mut a, mut b) = (p, p);
        a[k] += step;
        b[k] -= step;
        g[k] = shape.distance(a) - shape.distance(b);
    }
    normalized(g)
}

/// Squared distance and angle over their scales, both truncated.
fn data_terms(ctx: &Context<'_>, shape: &Prepared, centroid: Vec3, normal: Vec3) -> (f64, f64) {
    let d = shape.distance(centroid);
    let step = 1e-3 * ctx.topology.mean_edge_length;
    let a = match shape_normal(shape, centroid, step) {
        Some(n) => dot(n, normal).abs().min(1.0).acos(),
        None => std::f64::consts::FRAC_PI_2,
    };
    (d, if a.is_finite() { a } else { std::f64::consts::FRAC_PI_2 })
}

fn data_cost(
    ctx: &Context<'_>,
    shape: &Prepared,
    centroid: Vec3,
    normal: Vec3,
    s: &FaceScales,
) -> f64 {
    let (d, a) = data_terms(ctx, shape, centroid, normal);
    let cap = CLIP_SIGMAS * CLIP_SIGMAS;
    (d / s.distance).powi(2).min(cap) + (a / s.angle).powi(2).min(cap)
}

/// Scales of the data term per region: the RMS distance and angle of the region's own faces
/// (strided subsample), at least the mesh's (count-weighted median over the regions, floored by
/// the tessellation). A coarse primitive (a hole wall of a few facets) explains its own faces
/// at its own chord error, and keeps them.
fn face_scales(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &[FittedRegion],
    shapes: &[Option<Prepared>],
    faces: &Faces,
) -> Vec<FaceScales> {
    let per_region: Vec<Option<(f64, f64, f64)>> = regions
        .par_iter()
        .zip(shapes.par_iter())
        .map(|(r, shape)| {
            let shape = shape.as_ref()?;
            let stride = r.faces.len().div_ceil(ctx.options.fit_points.max(1)).max(1);
            let (mut dd, mut aa, mut n) = (0.0, 0.0, 0.0);
            for &f in r.faces.iter().step_by(stride) {
                let f = f as usize;
                let (d, a) = data_terms(ctx, shape, faces.centroids[f], ctx.face_normals[f]);
                dd += d * d;
                aa += a * a;
                n += 1.0;
            }
            (n >= 1.0).then(|| ((dd / n).sqrt(), (aa / n).sqrt(), r.faces.len() as f64))
        })
        .collect();
    let mut d: Vec<(f64, f64)> = per_region.iter().flatten().map(|x| (x.0, x.2)).collect();
    let mut a: Vec<(f64, f64)> = per_region.iter().flatten().map(|x| (x.1, x.2)).collect();
    let e = ctx.topology.mean_edge_length;
    let angle_floor = 4.0 * noise.floor / e;
    let mesh = FaceScales {
        distance: weighted_median(&mut d).unwrap_or(0.0).max(noise.floor),
        angle: weighted_median(&mut a).unwrap_or(0.0).max(angle_floor),
    };
    per_region
        .iter()
        .map(|x| match x {
            Some((dr, ar, _)) => {
                FaceScales { distance: dr.max(mesh.distance), angle: ar.max(mesh.angle) }
            }
            None => mesh,
        })
        .collect()
}
