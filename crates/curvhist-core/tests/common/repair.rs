//! Meshes with known answers, shared by the repair tests.

use std::collections::HashSet;
use std::f64::consts::TAU;

use curvhist_core::vec3;
use curvhist_core::{Mesh, Vec3};

/// The unit cube, 8 vertices (index = x + 2y + 4z), 12 outward faces.
pub fn cube_parts() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let vertices =
        (0..8).map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]).collect();
    let faces = vec![
        [0, 2, 1],
        [1, 2, 3], // z = 0
        [4, 5, 6],
        [5, 7, 6], // z = 1
        [0, 1, 5],
        [0, 5, 4], // y = 0
        [2, 6, 7],
        [2, 7, 3], // y = 1
        [0, 4, 6],
        [0, 6, 2], // x = 0
        [1, 3, 7],
        [1, 7, 5], // x = 1
    ];
    (vertices, faces)
}

/// Every face gets its own three vertices, as in a binary STL file.
pub fn soup(vertices: &[Vec3], faces: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let soup_vertices = faces.iter().flatten().map(|&v| vertices[v as usize]).collect();
    let soup_faces = (0..faces.len() as u32).map(|f| [3 * f, 3 * f + 1, 3 * f + 2]).collect();
    (soup_vertices, soup_faces)
}

pub fn flip(face: [u32; 3]) -> [u32; 3] {
    [face[0], face[2], face[1]]
}

pub fn translate(vertices: &[Vec3], offset: Vec3) -> Vec<Vec3> {
    vertices.iter().map(|&p| vec3::add(p, offset)).collect()
}

/// A strip of `quads` unit squares along x, two consistently oriented triangles each.
pub fn strip_parts(quads: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let vertices = (0..=quads).flat_map(|i| [[i as f64, 0.0, 0.0], [i as f64, 1.0, 0.0]]).collect();
    let faces = (0..quads)
        .flat_map(|i| {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            [[a, c, d], [a, d, b]]
        })
        .collect();
    (vertices, faces)
}

/// A Moebius strip of `quads` quads (two triangles each), consistently oriented except that
/// no consistent orientation exists.
pub fn moebius_parts(quads: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut vertices = Vec::new();
    for i in 0..quads {
        let t = TAU * i as f64 / quads as f64;
        let center = [3.0 * t.cos(), 3.0 * t.sin(), 0.0];
        // The width direction turns half a turn while going once around.
        let across = [(t / 2.0).cos() * t.cos(), (t / 2.0).cos() * t.sin(), (t / 2.0).sin()];
        vertices.push(vec3::add(center, across));
        vertices.push(vec3::sub(center, across));
    }
    let mut faces = Vec::new();
    for i in 0..quads {
        let (a, b) = (2 * i, 2 * i + 1);
        // After the last quad the strip comes back with its two sides exchanged.
        let (c, d) = if i + 1 < quads { (a + 2, b + 2) } else { (1, 0) };
        faces.push([a, c, d]);
        faces.push([a, d, b]);
    }
    (vertices, faces)
}

/// A torus of `rings` x `segments` quads (two outward triangles each).
pub fn torus_parts(rings: u32, segments: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (major, minor) = (3.0, 1.0);
    let mut vertices = Vec::new();
    for i in 0..rings {
        let u = TAU * i as f64 / rings as f64;
        for j in 0..segments {
            let v = TAU * j as f64 / segments as f64;
            let r = major + minor * v.cos();
            vertices.push([r * u.cos(), r * u.sin(), minor * v.sin()]);
        }
    }
    let index = |i: u32, j: u32| (i % rings) * segments + (j % segments);
    let mut faces = Vec::new();
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j + 1));
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    (vertices, faces)
}

pub fn mesh(parts: (Vec<Vec3>, Vec<[u32; 3]>)) -> Mesh {
    Mesh::new(parts.0, parts.1).expect("test mesh is valid")
}

/// Sum over faces of det(v0, v1, v2) / 6: positive when a closed mesh faces outward.
pub fn signed_volume(mesh: &Mesh) -> f64 {
    mesh.faces()
        .iter()
        .map(|face| {
            let [a, b, c] = face.map(|v| mesh.vertices()[v as usize]);
            vec3::dot(a, vec3::cross(b, c)) / 6.0
        })
        .sum()
}

/// No directed edge is used twice: neighbouring faces traverse shared edges oppositely.
pub fn is_consistently_oriented(faces: &[[u32; 3]]) -> bool {
    let mut directed = HashSet::new();
    faces.iter().all(|f| (0..3).all(|side| directed.insert((f[side], f[(side + 1) % 3]))))
}
