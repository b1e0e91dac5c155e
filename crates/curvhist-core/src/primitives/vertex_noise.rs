//! The mesh's vertex noise measured without any region or primitive: the residual of each
//! vertex against a local quadric (a 2-jet height field) fitted to its two rings, the same
//! local model the curvature estimator uses. A smooth surface, free form or primitive, is a
//! quadric to second order, so the residual holds the noise (plus third-order shape, small at
//! the scale of two rings); the median over vertices ignores the vertices near creases.
//!
//! Under white noise sigma along the normal, the centre's residual `r = h_0 - a` of a
//! least-squares fit whose design matrix is X has variance `sigma^2 (1 - H_00)`, H_00 being
//! its leverage `((X^T X)^-1)_00` (for the design column of ones). Hence the estimate
//! `sigma^2 = median(r^2 / (1 - H_00)) / 0.4549`, 0.4549 being the median of chi-square with
//! one degree of freedom. This is what the acceptance compares a fit's residuals with: the
//! noise a region's own residuals give is inflated when its fit is wrong, and on a free-form
//! scan every region's fit is.

use nalgebra::{Matrix6, Vector6};

use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::{dot, is_finite, sub, tangent_basis, Vec3};

/// Vertices measured at most (evenly strided): the median of 20,000 squared residuals is
/// within 1.5% of its limit (standard error of a chi-square median).
pub const NOISE_SAMPLE: usize = 20_000;

/// Median of chi-square with one degree of freedom.
const CHI2_1_MEDIAN: f64 = 0.454_936;

/// The mesh's vertex noise sigma along the normal (mesh units), or NaN when fewer than 10
/// vertices have a two-ring neighbourhood of at least 10 vertices.
pub fn jet_noise_sigma(mesh: &Mesh, topology: &Topology, normals: &[Vec3]) -> f64 {
    let n = mesh.vertex_count();
    let stride = n.div_ceil(NOISE_SAMPLE).max(1);
    let e = topology.mean_edge_length;
    let mut scaled: Vec<f64> = (0..n)
        .step_by(stride)
        .filter(|&v| !topology.boundary_vertex[v] && is_finite(normals[v]))
        .filter_map(|v| centre_residual(mesh, topology, normals[v], v, e))
        .collect();
    if scaled.len() < 10 {
        return f64::NAN;
    }
    let middle = scaled.len() / 2;
    let median = *scaled.select_nth_unstable_by(middle, |a, b| a.total_cmp(b)).1;
    (median / CHI2_1_MEDIAN).sqrt()
}

/// `r^2 / (1 - H_00)` of vertex `v` against the quadric fitted to its two rings, or `None`
/// when the neighbourhood is too small or the fit ill-posed.
fn centre_residual(
    mesh: &Mesh,
    topology: &Topology,
    normal: Vec3,
    v: usize,
    edge: f64,
) -> Option<f64> {
    let ring = two_ring(topology, v);
    if ring.len() < 10 {
        return None;
    }
    let (t1, t2) = tangent_basis(normal);
    let origin = mesh.vertices()[v];
    let mut xtx = Matrix6::<f64>::zeros();
    let mut xth = Vector6::<f64>::zeros();
    let mut add = |q: Vec3| {
        let (u, w, h) = (dot(q, t1) / edge, dot(q, t2) / edge, dot(q, normal) / edge);
        let x = Vector6::new(1.0, u, w, u * u, u * w, w * w);
        xtx += x * x.transpose();
        xth += x * h;
    };
    add([0.0; 3]);
    for &u in &ring {
        add(sub(mesh.vertices()[u as usize], origin));
    }
    let inverse = xtx.try_inverse()?;
    let coefficients = inverse * xth;
    let leverage = inverse[(0, 0)];
    if !(leverage.is_finite() && leverage < 0.95) {
        return None;
    }
    let residual = -coefficients[0] * edge; // h_0 = 0
    Some(residual * residual / (1.0 - leverage))
}

/// The vertices within two edges of `v` (not `v` itself), ascending.
fn two_ring(topology: &Topology, v: usize) -> Vec<u32> {
    let mut ring: Vec<u32> = topology.vertex_neighbors.row(v).to_vec();
    for &u in topology.vertex_neighbors.row(v) {
        ring.extend_from_slice(topology.vertex_neighbors.row(u as usize));
    }
    ring.sort_unstable();
    ring.dedup();
    ring.retain(|&u| u as usize != v);
    ring
}
