//! Test meshes of surfaces whose curvature is known in closed form: plane, sphere, cylinder,
//! torus, each near-uniform or irregular (jittered vertices, random quad diagonals), plus the
//! error measures the geometry tests share.
//!
//! Every builder returns the exact outward normal and principal curvatures at each vertex
//! (convex positive, kmin <= kmax) and, where it is unique, the direction of kmin.
use std::collections::HashMap;
use std::f64::consts::TAU;

use curvhist_core::curvature::Curvature;
use curvhist_core::topology::Topology;
use curvhist_core::vec3::{add, cross, dot, norm, normalized, scale, sub};
use curvhist_core::{Mesh, Vec3};

use super::rng::Rng;

/// How the surface is triangulated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tessellation {
    /// Grid with one diagonal direction (or a subdivided icosahedron for the sphere).
    Uniform,
    /// Vertices jittered within the surface and random quad diagonals.
    Irregular { seed: u64 },
}

/// A mesh with the exact differential geometry at its vertices.
pub struct AnalyticMesh {
    pub mesh: Mesh,
    pub normals: Vec<Vec3>,
    pub kmin: Vec<f64>,
    pub kmax: Vec<f64>,
    /// Direction of kmin where the principal directions are distinct.
    pub dmin: Vec<Option<Vec3>>,
}

/// Exact geometry at one surface point.
struct SurfacePoint {
    point: Vec3,
    normal: Vec3,
    kmin: f64,
    kmax: f64,
    dmin: Option<Vec3>,
}

impl AnalyticMesh {
    fn from_points(points: Vec<SurfacePoint>, faces: Vec<[u32; 3]>) -> AnalyticMesh {
        let vertices = points.iter().map(|p| p.point).collect();
        AnalyticMesh {
            mesh: Mesh::new(vertices, faces).expect("valid analytic mesh"),
            normals: points.iter().map(|p| p.normal).collect(),
            kmin: points.iter().map(|p| p.kmin).collect(),
            kmax: points.iter().map(|p| p.kmax).collect(),
            dmin: points.iter().map(|p| p.dmin).collect(),
        }
    }

    /// The same surface with every vertex moved along its exact normal by Gaussian noise of
    /// standard deviation `relative_sigma` times the mean edge length. The truth is kept.
    pub fn with_normal_noise(&self, relative_sigma: f64, seed: u64) -> AnalyticMesh {
        let sigma = relative_sigma * Topology::build(&self.mesh).mean_edge_length;
        let mut rng = Rng::new(seed);
        let vertices = (self.mesh.vertices().iter().zip(&self.normals))
            .map(|(&p, &n)| add(p, scale(n, sigma * rng.gaussian())))
            .collect();
        AnalyticMesh {
            mesh: Mesh::new(vertices, self.mesh.faces().to_vec()).expect("valid noisy mesh"),
            normals: self.normals.clone(),
            kmin: self.kmin.clone(),
            kmax: self.kmax.clone(),
            dmin: self.dmin.clone(),
        }
    }
}

/// Square [0, side]^2 in the plane z = 0, normal +z, `cells` quads a side.
pub fn plane(side: f64, cells: usize, tessellation: Tessellation) -> AnalyticMesh {
    parametric(cells, cells, [false, false], tessellation, |u, v| SurfacePoint {
        point: [side * u, side * v, 0.0],
        normal: [0.0, 0.0, 1.0],
        kmin: 0.0,
        kmax: 0.0,
        dmin: None,
    })
}

/// Open cylinder of axis z, from z = 0 to `height`: kmax = 1 / radius around, kmin = 0 along z.
pub fn cylinder(
    radius: f64,
    height: f64,
    around: usize,
    along: usize,
    tessellation: Tessellation,
) -> AnalyticMesh {
    parametric(around, along, [true, false], tessellation, |u, v| {
        let (sin, cos) = (TAU * u).sin_cos();
        SurfacePoint {
            point: [radius * cos, radius * sin, height * v],
            normal: [cos, sin, 0.0],
            kmin: 0.0,
            kmax: 1.0 / radius,
            dmin: Some([0.0, 0.0, 1.0]),
        }
    })
}

/// Torus of axis z: tube radius `minor` around a circle of radius `major`. With phi the angle
/// around the tube, kmax = 1 / minor (along the tube section) and
/// kmin = cos(phi) / (major + minor cos(phi)) along the parallel: positive outside, negative
/// (saddle) on the inner side.
pub fn torus(
    major: f64,
    minor: f64,
    around: usize,
    tube: usize,
    tessellation: Tessellation,
) -> AnalyticMesh {
    parametric(around, tube, [true, true], tessellation, |u, v| {
        let (sin_theta, cos_theta) = (TAU * u).sin_cos();
        let (sin_phi, cos_phi) = (TAU * v).sin_cos();
        let ring = major + minor * cos_phi;
        SurfacePoint {
            point: [ring * cos_theta, ring * sin_theta, minor * sin_phi],
            normal: [cos_phi * cos_theta, cos_phi * sin_theta, sin_phi],
            kmin: cos_phi / ring,
            kmax: 1.0 / minor,
            dmin: Some([-sin_theta, cos_theta, 0.0]),
        }
    })
}

/// Grid over (u, v) in [0, 1]^2, periodic in u and v as `[closed_u, closed_v]` say.
/// Triangles are counter-clockwise in (u, v), so outward when d/du x d/dv points outward.
fn parametric(
    cells_u: usize,
    cells_v: usize,
    [closed_u, closed_v]: [bool; 2],
    tessellation: Tessellation,
    surface: impl Fn(f64, f64) -> SurfacePoint,
) -> AnalyticMesh {
    let columns = if closed_u { cells_u } else { cells_u + 1 };
    let rows = if closed_v { cells_v } else { cells_v + 1 };
    let mut rng = match tessellation {
        Tessellation::Uniform => None,
        Tessellation::Irregular { seed } => Some(Rng::new(seed)),
    };
    let index = |i: usize, j: usize| ((j % rows) * columns + i % columns) as u32;

    let mut points = Vec::with_capacity(columns * rows);
    for j in 0..rows {
        for i in 0..columns {
            let on_u_edge = !closed_u && (i == 0 || i == cells_u);
            let on_v_edge = !closed_v && (j == 0 || j == cells_v);
            let (mut du, mut dv) = (0.0, 0.0);
            if let Some(rng) = rng.as_mut() {
                // A quarter cell keeps every triangle positively oriented.
                du = if on_u_edge { 0.0 } else { rng.symmetric(0.25) };
                dv = if on_v_edge { 0.0 } else { rng.symmetric(0.25) };
            }
            points
                .push(surface((i as f64 + du) / cells_u as f64, (j as f64 + dv) / cells_v as f64));
        }
    }

    let mut faces = Vec::with_capacity(2 * cells_u * cells_v);
    for j in 0..cells_v {
        for i in 0..cells_u {
            let [a, b, c, d] = [index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j + 1)];
            let other_diagonal = rng.as_mut().is_some_and(|rng| rng.coin());
            if other_diagonal {
                faces.extend([[a, b, d], [b, c, d]]);
            } else {
                faces.extend([[a, b, c], [a, c, d]]);
            }
        }
    }
    AnalyticMesh::from_points(points, faces)
}

/// Sphere of `radius` about the origin. Uniform: icosahedron subdivided `resolution` times
/// (20 * 4^resolution faces). Irregular: cube sphere with `resolution` cells per cube edge,
/// random diagonals and vertices jittered along the sphere.
pub fn sphere(radius: f64, resolution: usize, tessellation: Tessellation) -> AnalyticMesh {
    let (directions, faces) = match tessellation {
        Tessellation::Uniform => icosphere(resolution),
        Tessellation::Irregular { seed } => jittered_cube_sphere(resolution, &mut Rng::new(seed)),
    };
    let points = directions
        .into_iter()
        .map(|n| SurfacePoint {
            point: scale(n, radius),
            normal: n,
            kmin: 1.0 / radius,
            kmax: 1.0 / radius,
            dmin: None,
        })
        .collect();
    AnalyticMesh::from_points(points, faces)
}

fn icosphere(subdivisions: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut directions: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| normalized(p).unwrap())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, directions: &mut Vec<Vec3>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let m = add(directions[a as usize], directions[b as usize]);
                directions.push(normalized(m).unwrap());
                directions.len() as u32 - 1
            })
        };
        let mut finer = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let ab = midpoint(a, b, &mut directions);
            let bc = midpoint(b, c, &mut directions);
            let ca = midpoint(c, a, &mut directions);
            finer.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = finer;
    }
    (directions, faces)
}

/// Unit sphere from the surface of the cube [-1, 1]^3 cut in `cells` per edge.
fn jittered_cube_sphere(cells: usize, rng: &mut Rng) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut index_of: HashMap<[i64; 3], u32> = HashMap::new();
    let mut directions: Vec<Vec3> = Vec::new();
    let mut faces = Vec::new();
    let n = cells as i64;
    for axis in 0..3 {
        for side in [-n, n] {
            // (s, t) axes with e_s x e_t = outward normal of this cube face.
            let (s_axis, t_axis) = if side > 0 {
                ((axis + 1) % 3, (axis + 2) % 3)
            } else {
                ((axis + 2) % 3, (axis + 1) % 3)
            };
            let mut vertex = |s: i64, t: i64| {
                let mut lattice = [0i64; 3];
                lattice[axis] = side;
                lattice[s_axis] = 2 * s - n;
                lattice[t_axis] = 2 * t - n;
                *index_of.entry(lattice).or_insert_with(|| {
                    let p = lattice.map(|c| c as f64);
                    directions.push(normalized(p).unwrap());
                    directions.len() as u32 - 1
                })
            };
            for s in 0..n {
                for t in 0..n {
                    let [a, b, c, d] =
                        [vertex(s, t), vertex(s + 1, t), vertex(s + 1, t + 1), vertex(s, t + 1)];
                    if rng.coin() {
                        faces.extend([[a, b, d], [b, c, d]]);
                    } else {
                        faces.extend([[a, b, c], [a, c, d]]);
                    }
                }
            }
        }
    }
    // Jitter by up to a fifth of the smallest cell: near the cube corners a cell spans about
    // 1 / cells radians.
    let jitter = 0.2 / cells as f64;
    for d in directions.iter_mut() {
        let offset = [rng.symmetric(jitter), rng.symmetric(jitter), rng.symmetric(jitter)];
        let tangential = sub(offset, scale(*d, dot(offset, *d)));
        *d = normalized(add(*d, tangential)).unwrap();
    }
    (directions, faces)
}

/// Apply a rigid rotation (about axis `axis` by `angle`), then scale, to mesh and truth.
pub fn rotated_scaled(m: &AnalyticMesh, axis: Vec3, angle: f64, factor: f64) -> AnalyticMesh {
    let k = normalized(axis).unwrap();
    let (sin, cos) = angle.sin_cos();
    // Rodrigues' rotation formula.
    let rotate = |v: Vec3| {
        add(add(scale(v, cos), scale(cross(k, v), sin)), scale(k, dot(k, v) * (1.0 - cos)))
    };
    let vertices = m.mesh.vertices().iter().map(|&p| scale(rotate(p), factor)).collect();
    AnalyticMesh {
        mesh: Mesh::new(vertices, m.mesh.faces().to_vec()).unwrap(),
        normals: m.normals.iter().map(|&n| rotate(n)).collect(),
        kmin: m.kmin.iter().map(|k| k / factor).collect(),
        kmax: m.kmax.iter().map(|k| k / factor).collect(),
        dmin: m.dmin.iter().map(|d| d.map(rotate)).collect(),
    }
}

/// Vertices farther than `depth` edges from any boundary vertex.
pub fn interior_vertices(topology: &Topology, depth: usize) -> Vec<usize> {
    let n = topology.boundary_vertex.len();
    let mut distance: Vec<usize> = vec![usize::MAX; n];
    let mut frontier: Vec<usize> = (0..n).filter(|&v| topology.boundary_vertex[v]).collect();
    frontier.iter().for_each(|&v| distance[v] = 0);
    let mut level = 0;
    while !frontier.is_empty() && level < depth {
        level += 1;
        let mut next = Vec::new();
        for &v in &frontier {
            for &w in topology.vertex_neighbors.row(v) {
                if distance[w as usize] == usize::MAX {
                    distance[w as usize] = level;
                    next.push(w as usize);
                }
            }
        }
        frontier = next;
    }
    (0..n).filter(|&v| distance[v] > depth).collect()
}

/// Error of an estimate against the truth over some vertices, in units of `reference`
/// curvature (e.g. 1 / radius): root mean square, median and maximum over kmin and kmax.
#[derive(Debug, Clone, Copy)]
pub struct CurvatureError {
    pub rms: f64,
    pub median: f64,
    pub max: f64,
    /// Vertices among those measured whose estimate was NaN.
    pub undefined: usize,
}

pub fn curvature_error(
    estimate: &Curvature,
    truth: &AnalyticMesh,
    vertices: &[usize],
    reference: f64,
) -> CurvatureError {
    let defined: Vec<usize> =
        vertices.iter().copied().filter(|&v| !estimate.kmin[v].is_nan()).collect();
    let mut errors: Vec<f64> = defined
        .iter()
        .flat_map(|&v| [estimate.kmin[v] - truth.kmin[v], estimate.kmax[v] - truth.kmax[v]])
        .map(|error| error.abs() / reference)
        .collect();
    errors.sort_by(f64::total_cmp);
    let mean_square = errors.iter().map(|e| e * e).sum::<f64>() / errors.len().max(1) as f64;
    CurvatureError {
        rms: mean_square.sqrt(),
        median: errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN),
        max: errors.last().copied().unwrap_or(f64::NAN),
        undefined: vertices.len() - defined.len(),
    }
}

/// Angle in degrees between two lines (directions up to sign).
pub fn line_angle_degrees(a: Vec3, b: Vec3) -> f64 {
    (dot(a, b).abs() / (norm(a) * norm(b))).min(1.0).acos().to_degrees()
}
