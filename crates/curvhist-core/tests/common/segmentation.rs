//! Meshes with known per-face primitives for the segmentation tests and bench.

use std::collections::HashMap;

use curvhist_core::{Mesh, Vec3};

/// Grid mesh of a parametric surface: `rows x cols` quads split in two triangles; `point` is
/// called row by row (i, then j).
pub fn grid(rows: usize, cols: usize, mut point: impl FnMut(usize, usize) -> Vec3) -> Mesh {
    let mut vertices = Vec::new();
    for i in 0..=rows {
        for j in 0..=cols {
            vertices.push(point(i, j));
        }
    }
    let id = |i: usize, j: usize| (i * (cols + 1) + j) as u32;
    let mut faces = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::new(vertices, faces).expect("valid grid")
}

/// An axis-aligned box of `n = [nx, ny, nz]` grid steps of `step` along each axis, outward
/// oriented, with the side (0..6: -x, +x, -y, +y, -z, +z) of every face.
pub fn grid_box(n: [usize; 3], step: f64) -> (Mesh, Vec<u32>) {
    let mut index: HashMap<[usize; 3], u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    let mut sides = Vec::new();
    let mut vertex = |p: [usize; 3], vertices: &mut Vec<[f64; 3]>| -> u32 {
        *index.entry(p).or_insert_with(|| {
            vertices.push([p[0] as f64 * step, p[1] as f64 * step, p[2] as f64 * step]);
            (vertices.len() - 1) as u32
        })
    };
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for high in [false, true] {
            let side = (2 * axis + high as usize) as u32;
            for i in 0..n[u] {
                for j in 0..n[v] {
                    let corner = |di: usize, dj: usize| {
                        let mut p = [0; 3];
                        p[axis] = if high { n[axis] } else { 0 };
                        p[u] = i + di;
                        p[v] = j + dj;
                        p
                    };
                    let [a, b, c, d] = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                        .map(|p| vertex(p, &mut vertices));
                    // (u, v) order makes the normal +axis: outward on the high side.
                    let quad = if high { [[a, b, c], [a, c, d]] } else { [[a, c, b], [a, d, c]] };
                    faces.extend(quad);
                    sides.extend([side, side]);
                }
            }
        }
    }
    (Mesh::new(vertices, faces).expect("valid box"), sides)
}

/// Share of the faces of each region in its main true part (lowest over the regions; parts
/// 0, 1 and 2).
pub fn worst_purity(labels: &[i32], truth: &[i32]) -> f64 {
    let regions = labels.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
    let mut counts = vec![[0usize; 3]; regions];
    for (&l, &t) in labels.iter().zip(truth) {
        counts[l as usize][t as usize] += 1;
    }
    counts
        .iter()
        .filter(|c| c.iter().sum::<usize>() > 0)
        .map(|c| *c.iter().max().unwrap() as f64 / c.iter().sum::<usize>() as f64)
        .fold(1.0, f64::min)
}

/// The profile of a plane-fillet-plane blend in the xz plane: two planes `flat` long at a right
/// angle joined by a tangent quarter-cylinder fillet of `radius`, in face columns of size `h`.
pub struct Blend {
    pub h: f64,
    pub flat: f64,
    pub radius: f64,
}

impl Blend {
    /// Face columns of each plane.
    pub fn run(&self) -> usize {
        (self.flat / self.h) as usize
    }

    /// Face columns of the fillet.
    pub fn arc(&self) -> usize {
        (std::f64::consts::FRAC_PI_2 * self.radius / self.h).round() as usize
    }

    /// All face columns; face `f` of the mesh lies in column `(f / 2) % columns()`.
    pub fn columns(&self) -> usize {
        2 * self.run() + self.arc()
    }

    /// Point (x, z) and unit normal (x, z) of vertex column `j`.
    fn profile(&self, j: usize) -> (f64, f64, [f64; 2]) {
        let (run, arc, h, r) = (self.run(), self.arc(), self.h, self.radius);
        if j <= run {
            (-self.flat + h * j as f64, 0.0, [0.0, 1.0])
        } else if j <= run + arc {
            let t = std::f64::consts::FRAC_PI_2 * (j - run) as f64 / arc as f64;
            (r * t.sin(), -r + r * t.cos(), [t.sin(), t.cos()])
        } else {
            (r, -r - h * (j - run - arc) as f64, [1.0, 0.0])
        }
    }

    /// The blend extruded along y over `rows` rows, vertices moved along the normal by
    /// Gaussian noise of `noise` x h (the shared `Rng` of `seed`, drawn row by row).
    pub fn mesh(&self, rows: usize, noise: f64, seed: u64) -> Mesh {
        let cols = self.columns();
        let mut rng = super::rng::Rng::new(seed);
        let mut points = vec![[0.0; 3]; (rows + 1) * (cols + 1)];
        for i in 0..=rows {
            for j in 0..=cols {
                let (x, z, n) = self.profile(j);
                let d = noise * self.h * rng.gaussian();
                points[i * (cols + 1) + j] = [x + d * n[0], self.h * i as f64, z + d * n[1]];
            }
        }
        grid(rows, cols, |i, j| points[i * (cols + 1) + j])
    }
}
