//! Bilateral normal filtering (Zheng, Fu, Au and Tai 2011, "Bilateral normal filtering for mesh
//! denoising", the local iterative scheme), measured as an input of the eq. 3 curvature
//! estimator against the wider rings used today (issue 9). Not part of the pipeline: see
//! `docs/segmentation.md` for the figures and `bench/normal_filtering_synthetic.py`.
//!
//! 1. Face normals are filtered, `normal_iterations` times:
//!    `n_i <- normalize(sum_j A_j W_s(|c_i - c_j|) W_r(|n_i - n_j|) n_j)` over the faces `j`
//!    sharing a vertex with face `i` (itself included), `A_j` the face area, `c_j` its centroid,
//!    `W_s` and `W_r` Gaussians of widths `sigma_s` (`sigma_spatial` times the mean distance
//!    between the centroids of edge-adjacent faces: scale-free) and `sigma_r` (`sigma_range`,
//!    on the difference of unit normals). Faces across a crease differ by more than `sigma_r`
//!    and do not mix: the filter smooths noise and keeps creases.
//! 2. Vertices are moved to fit the filtered normals (Sun et al. 2007, the update Zheng et al.
//!    use), `vertex_iterations` times: `x_i <- x_i + 1/|F_i| sum_{f in F_i} n_f (n_f . (c_f -
//!    x_i))`, centroids recomputed every step.
//!
//! Every step is a Jacobi sweep over fixed inputs: the result does not depend on the thread
//! count.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::topology::{Csr, Topology};
use crate::vec3::{add, cross, dot, norm, normalized, scale, sub};
use crate::Vec3;

/// Options of [`bilateral_filter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BilateralOptions {
    /// Range kernel width on `|n_i - n_j|` (unit normals). Default 0.35, the middle of the
    /// 0.2-0.6 range Zheng et al. recommend.
    pub sigma_range: f64,
    /// Spatial kernel width in mean distances between adjacent face centroids. Default 1.
    pub sigma_spatial: f64,
    /// Normal filtering passes. Default 10.
    pub normal_iterations: usize,
    /// Vertex update passes (0: positions kept). Default 10.
    pub vertex_iterations: usize,
}

impl Default for BilateralOptions {
    fn default() -> Self {
        BilateralOptions {
            sigma_range: 0.35,
            sigma_spatial: 1.0,
            normal_iterations: 10,
            vertex_iterations: 10,
        }
    }
}

/// Filtered face normals and the vertex positions updated to fit them.
#[derive(Debug, Clone)]
pub struct Filtered {
    pub vertices: Vec<Vec3>,
    /// Unit filtered normal of each face (`[NaN; 3]` where undefined).
    pub face_normals: Vec<Vec3>,
}

impl Filtered {
    /// Unit vertex normals: the area-weighted mean of the filtered normals of the faces around
    /// each vertex (areas of the updated mesh), `[NaN; 3]` where undefined.
    pub fn vertex_normals(&self, mesh: &Mesh, topology: &Topology) -> Vec<Vec3> {
        let areas = face_areas(&self.vertices, mesh.faces());
        (0..mesh.vertex_count())
            .into_par_iter()
            .map(|v| {
                let sum = topology.vertex_faces.row(v).iter().fold([0.0; 3], |sum, &f| {
                    let n = self.face_normals[f as usize];
                    if n.iter().all(|c| c.is_finite()) {
                        add(sum, scale(n, areas[f as usize]))
                    } else {
                        sum
                    }
                });
                normalized(sum).unwrap_or([f64::NAN; 3])
            })
            .collect()
    }
}

/// Bilateral normal filtering then vertex update (module doc).
///
/// Errors: [`Error::InvalidParameter`] for non-positive kernel widths or a topology of another
/// mesh.
pub fn bilateral_filter(
    mesh: &Mesh,
    topology: &Topology,
    options: &BilateralOptions,
) -> Result<Filtered> {
    check(mesh, topology, options)?;
    let faces = mesh.faces();
    let centroids = face_centroids(mesh.vertices(), faces);
    let neighbourhood = vertex_sharing_faces(faces, topology)?;
    let spacing = mean_adjacent_centroid_distance(&centroids, topology);
    let sigma_s = options.sigma_spatial * spacing;
    let weights =
        spatial_weights(&neighbourhood, &centroids, &face_areas(mesh.vertices(), faces), sigma_s);
    let mut normals = crate::normals::face_normals(mesh);
    for _ in 0..options.normal_iterations {
        normals = filter_normals(&normals, &neighbourhood, &weights, options.sigma_range);
    }
    let mut vertices = mesh.vertices().to_vec();
    for _ in 0..options.vertex_iterations {
        vertices = update_vertices(&vertices, faces, topology, &normals);
    }
    Ok(Filtered { vertices, face_normals: normals })
}

fn check(mesh: &Mesh, topology: &Topology, options: &BilateralOptions) -> Result<()> {
    let positive = |x: f64| x > 0.0 && x.is_finite();
    if !positive(options.sigma_range) || !positive(options.sigma_spatial) {
        return Err(Error::InvalidParameter(format!(
            "sigma_range and sigma_spatial must be positive, got {} and {}",
            options.sigma_range, options.sigma_spatial
        )));
    }
    if topology.vertex_faces.len() != mesh.vertex_count()
        || topology.face_neighbors.len() != mesh.face_count()
    {
        return Err(Error::InvalidParameter("topology does not belong to this mesh".into()));
    }
    Ok(())
}

fn face_centroids(vertices: &[Vec3], faces: &[[u32; 3]]) -> Vec<Vec3> {
    faces
        .par_iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| vertices[v as usize]);
            scale(add(add(a, b), c), 1.0 / 3.0)
        })
        .collect()
}

fn face_areas(vertices: &[Vec3], faces: &[[u32; 3]]) -> Vec<f64> {
    faces
        .par_iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| vertices[v as usize]);
            0.5 * norm(cross(sub(b, a), sub(c, a)))
        })
        .collect()
}

/// For each face, the faces sharing at least one vertex with it (itself included), ascending.
/// [`Error::TopologyTooLarge`] when the rows hold more than `u32::MAX` entries in all.
fn vertex_sharing_faces(faces: &[[u32; 3]], topology: &Topology) -> Result<Csr> {
    let rows: Vec<Vec<u32>> = faces
        .par_iter()
        .map(|face| {
            let mut row: Vec<u32> =
                face.iter().flat_map(|&v| topology.vertex_faces.row(v as usize)).copied().collect();
            row.sort_unstable();
            row.dedup();
            row
        })
        .collect();
    let mut offsets = Vec::with_capacity(rows.len() + 1);
    let mut total = 0u64;
    offsets.push(0);
    for row in &rows {
        total += row.len() as u64;
        let entries = u32::try_from(total).map_err(|_| Error::TopologyTooLarge {
            what: "vertex-sharing face neighbourhoods",
            entries: total,
        })?;
        offsets.push(entries);
    }
    Ok(Csr { offsets, indices: rows.concat() })
}

/// Mean distance between the centroids of edge-adjacent faces (1 for a mesh without any).
fn mean_adjacent_centroid_distance(centroids: &[Vec3], topology: &Topology) -> f64 {
    let (sum, count) = (0..centroids.len())
        .into_par_iter()
        .map(|f| {
            let row = topology.face_neighbors.row(f);
            let sum: f64 =
                row.iter().map(|&g| norm(sub(centroids[f], centroids[g as usize]))).sum();
            (sum, row.len())
        })
        .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if count > 0 && sum > 0.0 {
        sum / count as f64
    } else {
        1.0
    }
}

/// `A_j W_s(|c_i - c_j|)` for every entry of the neighbourhood (fixed during the filtering).
fn spatial_weights(
    neighbourhood: &Csr,
    centroids: &[Vec3],
    areas: &[f64],
    sigma_s: f64,
) -> Vec<f64> {
    let inverse = -0.5 / (sigma_s * sigma_s);
    (0..neighbourhood.len())
        .into_par_iter()
        .flat_map_iter(|f| {
            neighbourhood.row(f).iter().map(move |&g| {
                let d = sub(centroids[f], centroids[g as usize]);
                areas[g as usize] * (inverse * dot(d, d)).exp()
            })
        })
        .collect()
}

/// One bilateral pass over the face normals; undefined normals stay undefined and are left out.
fn filter_normals(
    normals: &[Vec3],
    neighbourhood: &Csr,
    weights: &[f64],
    sigma_r: f64,
) -> Vec<Vec3> {
    let inverse = -0.5 / (sigma_r * sigma_r);
    (0..normals.len())
        .into_par_iter()
        .map(|f| {
            let own = normals[f];
            if !own.iter().all(|c| c.is_finite()) {
                return own;
            }
            let start = neighbourhood.row_start(f);
            let sum = neighbourhood.row(f).iter().enumerate().fold([0.0; 3], |sum, (k, &g)| {
                let n = normals[g as usize];
                if !n.iter().all(|c| c.is_finite()) {
                    return sum;
                }
                let d = sub(own, n);
                add(sum, scale(n, weights[start + k] * (inverse * dot(d, d)).exp()))
            });
            normalized(sum).unwrap_or(own)
        })
        .collect()
}

/// One vertex update: each vertex moves to fit the planes of its faces' filtered normals
/// through their centroids (averaged).
fn update_vertices(
    vertices: &[Vec3],
    faces: &[[u32; 3]],
    topology: &Topology,
    normals: &[Vec3],
) -> Vec<Vec3> {
    let centroids = face_centroids(vertices, faces);
    (0..vertices.len())
        .into_par_iter()
        .map(|v| {
            let x = vertices[v];
            let (shift, count) = topology.vertex_faces.row(v).iter().fold(
                ([0.0; 3], 0usize),
                |(shift, count), &f| {
                    let n = normals[f as usize];
                    if !n.iter().all(|c| c.is_finite()) {
                        return (shift, count);
                    }
                    let offset = dot(n, sub(centroids[f as usize], x));
                    (add(shift, scale(n, offset)), count + 1)
                },
            );
            if count == 0 {
                x
            } else {
                add(x, scale(shift, 1.0 / count as f64))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of `n` x `n` quads (two triangles each) in the plane z = 0, folded along x = n/2
    /// by `fold_degrees` when given; heights `noise(i, j)` added along z.
    fn grid(n: usize, fold_degrees: f64, noise: impl Fn(usize, usize) -> f64) -> Mesh {
        let (s, c) = fold_degrees.to_radians().sin_cos();
        let half = n as f64 / 2.0;
        let mut vertices = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let x = i as f64;
                let (x, z) =
                    if x > half { (half + (x - half) * c, (x - half) * s) } else { (x, 0.0) };
                vertices.push([x, j as f64, z + noise(i, j)]);
            }
        }
        let mut faces = Vec::new();
        let at = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                faces.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                faces.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        Mesh::new(vertices, faces).unwrap()
    }

    /// Deterministic pseudo-noise in [-amplitude, amplitude].
    fn hash_noise(amplitude: f64) -> impl Fn(usize, usize) -> f64 {
        move |i, j| {
            let h = (i as u64).wrapping_mul(0x9E3779B97F4A7C15)
                ^ (j as u64).wrapping_mul(0xC2B2AE3D27D4EB4F);
            let u = (h.wrapping_mul(0xD6E8FEB86659FD93) >> 11) as f64 / (1u64 << 53) as f64;
            amplitude * (2.0 * u - 1.0)
        }
    }

    fn deviation_from_plane(normals: &[Vec3], expected: Vec3) -> f64 {
        normals.iter().map(|&n| dot(n, expected).clamp(-1.0, 1.0).acos()).fold(0.0, f64::max)
    }

    #[test]
    fn a_noisy_plane_becomes_flatter() {
        let mesh = grid(16, 0.0, hash_noise(0.1));
        let topology = Topology::build(&mesh);
        let before = deviation_from_plane(&crate::normals::face_normals(&mesh), [0.0, 0.0, 1.0]);
        let filtered = bilateral_filter(&mesh, &topology, &BilateralOptions::default()).unwrap();
        let after = deviation_from_plane(&filtered.face_normals, [0.0, 0.0, 1.0]);
        assert!(after < 0.25 * before, "max normal deviation {before} -> {after} rad");
        let z: Vec<f64> = filtered.vertices.iter().map(|p| p[2]).collect();
        let spread =
            z.iter().cloned().fold(f64::MIN, f64::max) - z.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread < 0.2, "heights spread {spread} after the vertex update (0.2 before)");
    }

    /// Largest turn (radians) of a face normal by the filter.
    fn largest_turn(mesh: &Mesh, options: &BilateralOptions) -> f64 {
        let topology = Topology::build(mesh);
        let filtered = bilateral_filter(mesh, &topology, options).unwrap();
        let original = crate::normals::face_normals(mesh);
        original
            .iter()
            .zip(&filtered.face_normals)
            .map(|(&a, &b)| dot(a, b).clamp(-1.0, 1.0).acos())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_crease_is_kept_where_a_plain_average_rounds_it() {
        // A 60-degree fold: the range kernel keeps the faces along it within 5 degrees of
        // their side's normal; without it (a huge range width) they turn by over 15.
        let mesh = grid(16, 60.0, |_, _| 0.0);
        let bilateral = largest_turn(&mesh, &BilateralOptions::default());
        let plain =
            largest_turn(&mesh, &BilateralOptions { sigma_range: 1e3, ..Default::default() });
        assert!(bilateral < 5f64.to_radians(), "a face normal turned by {bilateral} rad");
        assert!(plain > 15f64.to_radians(), "plain average turned by {plain} rad only");
    }

    #[test]
    fn invalid_widths_are_errors() {
        let mesh = grid(2, 0.0, |_, _| 0.0);
        let topology = Topology::build(&mesh);
        let options = BilateralOptions { sigma_range: 0.0, ..Default::default() };
        assert!(matches!(
            bilateral_filter(&mesh, &topology, &options),
            Err(Error::InvalidParameter(_))
        ));
    }
}
