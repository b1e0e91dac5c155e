//! Mesh topology: vertex one-ring adjacency, vertex-face incidence and face adjacency as
//! compressed sparse rows (CSR), boundary vertices, edge statistics.
//!
//! Everything is built by counting sorts over the faces (no hashing), so the cost is linear in
//! the mesh size. Degenerate faces are tolerated: a corner repeating an earlier corner of the
//! same face is ignored, and so is an edge from a vertex to itself.

use rayon::prelude::*;
use std::convert::Infallible;

use crate::mesh::Mesh;
use crate::vec3;

/// Compressed sparse rows: row `i` is `indices[offsets[i]..offsets[i + 1]]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Csr {
    pub offsets: Vec<usize>,
    pub indices: Vec<u32>,
}

impl Csr {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Entries of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }
}

/// Everything the later stages need to know about connectivity. Built in time linear in the
/// mesh size.
#[derive(Debug, Clone)]
pub struct Topology {
    /// Vertices sharing an edge with each vertex, sorted ascending, no duplicates.
    pub vertex_neighbors: Csr,
    /// Faces incident to each vertex, sorted ascending.
    pub vertex_faces: Csr,
    /// Faces sharing an edge with each face (all of them on non-manifold edges), sorted.
    pub face_neighbors: Csr,
    /// True for vertices on a boundary edge (an edge with exactly one face).
    pub boundary_vertex: Vec<bool>,
    /// Mean length of the unique edges (NaN if the mesh has no edge, e.g. only
    /// fully degenerate faces).
    pub mean_edge_length: f64,
    pub edge_count: usize,
    pub boundary_edge_count: usize,
    /// Edges shared by more than two faces.
    pub non_manifold_edge_count: usize,
}

impl Topology {
    /// Build the topology of a mesh. Never panics: non-manifold edges, isolated vertices,
    /// several components and degenerate faces are all accepted.
    pub fn build(mesh: &Mesh) -> Topology {
        let Ok(topology) = Self::build_with_checkpoint(mesh, || Ok::<(), Infallible>(()));
        topology
    }

    /// [`Topology::build`] that stops with [`crate::Error::Cancelled`] between its phases once
    /// [`crate::cancel::request`] was called.
    pub fn try_build(mesh: &Mesh) -> crate::Result<Topology> {
        Self::build_with_checkpoint(mesh, crate::cancel::check)
    }

    fn build_with_checkpoint<E>(
        mesh: &Mesh,
        checkpoint: impl Fn() -> Result<(), E>,
    ) -> Result<Topology, E> {
        let vertex_count = mesh.vertex_count();
        let faces = mesh.faces();
        // The stages are independent once the edges are known: run them side by side.
        let (vertex_faces, edges) = rayon::join(
            || vertex_faces(faces, vertex_count),
            || EdgeTable::build(faces, vertex_count),
        );
        checkpoint()?;
        let ((vertex_neighbors, face_neighbors), (boundary_vertex, mean_edge_length)) = rayon::join(
            || {
                rayon::join(
                    || edges.vertex_neighbors(vertex_count),
                    || edges.face_neighbors(faces.len()),
                )
            },
            || {
                rayon::join(
                    || edges.boundary_vertices(vertex_count),
                    || edges.mean_length(mesh.vertices()),
                )
            },
        );
        Ok(Topology {
            vertex_neighbors,
            vertex_faces,
            face_neighbors,
            boundary_vertex,
            mean_edge_length,
            edge_count: edges.len(),
            boundary_edge_count: edges.count_with_faces(|n| n == 1),
            non_manifold_edge_count: edges.count_with_faces(|n| n > 2),
        })
    }

    /// Vertices within `rings` edges of `vertex`, the vertex itself excluded, ring by ring
    /// (breadth-first order, deterministic). `rings = 1` is the one-ring row itself and does
    /// not touch `scratch`. Out-of-range vertices and `rings = 0` give an empty slice.
    pub fn ring_neighborhood<'a>(
        &'a self,
        vertex: usize,
        rings: usize,
        scratch: &'a mut RingScratch,
    ) -> &'a [u32] {
        if vertex >= self.vertex_neighbors.len() || rings == 0 {
            return &[];
        }
        if rings == 1 {
            return self.vertex_neighbors.row(vertex);
        }
        scratch.breadth_first(&self.vertex_neighbors, vertex, rings)
    }
}

/// Reusable buffers of [`Topology::ring_neighborhood`]: one per thread, allocated on first
/// multi-ring use, so a query never allocates once the buffers have grown.
#[derive(Debug, Clone, Default)]
pub struct RingScratch {
    /// `marks[v] == stamp` means v was reached by the current query.
    marks: Vec<u32>,
    stamp: u32,
    found: Vec<u32>,
}

impl RingScratch {
    pub fn new() -> Self {
        Self::default()
    }

    fn breadth_first(&mut self, adjacency: &Csr, start: usize, rings: usize) -> &[u32] {
        self.begin_query(adjacency.len());
        self.marks[start] = self.stamp;
        self.found.clear();
        self.visit_neighbors(adjacency, start);
        let mut ring_begin = 0;
        for _ in 1..rings {
            let ring_end = self.found.len();
            if ring_begin == ring_end {
                break;
            }
            for i in ring_begin..ring_end {
                self.visit_neighbors(adjacency, self.found[i] as usize);
            }
            ring_begin = ring_end;
        }
        &self.found
    }

    fn begin_query(&mut self, vertex_count: usize) {
        if self.marks.len() < vertex_count {
            self.marks.resize(vertex_count, 0);
        }
        if self.stamp == u32::MAX {
            self.marks.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
    }

    fn visit_neighbors(&mut self, adjacency: &Csr, vertex: usize) {
        for &neighbor in adjacency.row(vertex) {
            let mark = &mut self.marks[neighbor as usize];
            if *mark != self.stamp {
                *mark = self.stamp;
                self.found.push(neighbor);
            }
        }
    }
}

/// The corners of a face that do not repeat an earlier corner (all three unless degenerate).
#[inline]
fn distinct_corners(face: &[u32; 3]) -> impl Iterator<Item = u32> + '_ {
    (0..3).filter(move |&k| !face[..k].contains(&face[k])).map(move |k| face[k])
}

/// The three edges of a face as (lower, upper) vertex pairs, self-loops left out.
#[inline]
fn face_edges(face: &[u32; 3]) -> impl Iterator<Item = (u32, u32)> + '_ {
    (0..3).filter_map(move |k| {
        let (a, b) = (face[k], face[(k + 1) % 3]);
        (a != b).then(|| (a.min(b), a.max(b)))
    })
}

/// Row offsets from row lengths (exclusive prefix sum).
fn offsets_from_counts(counts: &[u32]) -> Vec<usize> {
    let mut offsets = Vec::with_capacity(counts.len() + 1);
    let mut total = 0usize;
    offsets.push(0);
    for &count in counts {
        total += count as usize;
        offsets.push(total);
    }
    offsets
}

/// Apply `f` to every row of a CSR-shaped buffer, rows in parallel (rows are disjoint).
fn par_for_each_row<T: Send, F: Fn(&mut [T]) + Sync>(offsets: &[usize], data: &mut [T], f: &F) {
    const ROWS_PER_TASK: usize = 8192;
    let rows = offsets.len() - 1;
    let base = offsets[0];
    if rows <= ROWS_PER_TASK {
        for row in 0..rows {
            f(&mut data[offsets[row] - base..offsets[row + 1] - base]);
        }
        return;
    }
    let middle = rows / 2;
    let (left, right) = data.split_at_mut(offsets[middle] - base);
    rayon::join(
        || par_for_each_row(&offsets[..=middle], left, f),
        || par_for_each_row(&offsets[middle..], right, f),
    );
}

/// Faces of each vertex; filling in face order leaves every row sorted.
fn vertex_faces(faces: &[[u32; 3]], vertex_count: usize) -> Csr {
    let mut counts = vec![0u32; vertex_count];
    for face in faces {
        distinct_corners(face).for_each(|v| counts[v as usize] += 1);
    }
    let offsets = offsets_from_counts(&counts);
    let mut cursor = offsets[..vertex_count].to_vec();
    let mut indices = vec![0u32; offsets[vertex_count]];
    for (f, face) in faces.iter().enumerate() {
        for v in distinct_corners(face) {
            indices[cursor[v as usize]] = f as u32;
            cursor[v as usize] += 1;
        }
    }
    Csr { offsets, indices }
}

/// The unique edges, sorted by (lower, upper) endpoint, with the distinct faces of each.
struct EdgeTable {
    endpoints: Vec<[u32; 2]>,
    faces: Csr,
}

impl EdgeTable {
    fn build(faces: &[[u32; 3]], vertex_count: usize) -> EdgeTable {
        let (offsets, mut keys) = half_edges_by_lower_vertex(faces, vertex_count);
        par_for_each_row(&offsets, &mut keys, &|row: &mut [u64]| row.sort_unstable());

        let mut endpoints = Vec::with_capacity(keys.len() / 2);
        let mut edge_offsets = Vec::with_capacity(keys.len() / 2 + 1);
        let mut edge_faces = Vec::with_capacity(keys.len());
        for lower in 0..vertex_count {
            let row = &keys[offsets[lower]..offsets[lower + 1]];
            for (i, &key) in row.iter().enumerate() {
                let (upper, face) = unpack(key);
                let previous = (i > 0).then(|| unpack(row[i - 1]));
                if previous.map(|(u, _)| u) != Some(upper) {
                    edge_offsets.push(edge_faces.len());
                    endpoints.push([lower as u32, upper]);
                    edge_faces.push(face);
                } else if previous.map(|(_, f)| f) != Some(face) {
                    edge_faces.push(face);
                }
            }
        }
        edge_offsets.push(edge_faces.len());
        EdgeTable { endpoints, faces: Csr { offsets: edge_offsets, indices: edge_faces } }
    }

    fn len(&self) -> usize {
        self.endpoints.len()
    }

    fn count_with_faces(&self, predicate: impl Fn(usize) -> bool) -> usize {
        (0..self.len()).filter(|&e| predicate(self.faces.row(e).len())).count()
    }

    /// One-ring rows. Edges come sorted by lower endpoint, so each row receives first its
    /// lower neighbours in ascending order, then its upper ones: rows are sorted as filled.
    fn vertex_neighbors(&self, vertex_count: usize) -> Csr {
        let mut counts = vec![0u32; vertex_count];
        for &[a, b] in &self.endpoints {
            counts[a as usize] += 1;
            counts[b as usize] += 1;
        }
        let offsets = offsets_from_counts(&counts);
        let mut cursor = offsets[..vertex_count].to_vec();
        let mut indices = vec![0u32; offsets[vertex_count]];
        for &[a, b] in &self.endpoints {
            indices[cursor[a as usize]] = b;
            cursor[a as usize] += 1;
            indices[cursor[b as usize]] = a;
            cursor[b as usize] += 1;
        }
        Csr { offsets, indices }
    }

    /// Faces sharing an edge with each face; a face touching another along two edges (folded
    /// degenerate faces) lists it once.
    fn face_neighbors(&self, face_count: usize) -> Csr {
        let mut counts = vec![0u32; face_count];
        for edge in 0..self.len() {
            let sharing = self.faces.row(edge);
            sharing.iter().for_each(|&f| counts[f as usize] += sharing.len() as u32 - 1);
        }
        let offsets = offsets_from_counts(&counts);
        let mut cursor = offsets[..face_count].to_vec();
        let mut indices = vec![0u32; offsets[face_count]];
        for edge in 0..self.len() {
            let sharing = self.faces.row(edge);
            for &f in sharing {
                for &g in sharing.iter().filter(|&&g| g != f) {
                    indices[cursor[f as usize]] = g;
                    cursor[f as usize] += 1;
                }
            }
        }
        par_for_each_row(&offsets, &mut indices, &|row: &mut [u32]| row.sort_unstable());
        remove_duplicates_in_sorted_rows(Csr { offsets, indices })
    }

    fn boundary_vertices(&self, vertex_count: usize) -> Vec<bool> {
        let mut boundary = vec![false; vertex_count];
        for (edge, &[a, b]) in self.endpoints.iter().enumerate() {
            if self.faces.row(edge).len() == 1 {
                boundary[a as usize] = true;
                boundary[b as usize] = true;
            }
        }
        boundary
    }

    /// Mean edge length, summed in fixed chunks so the result does not depend on thread count.
    fn mean_length(&self, vertices: &[crate::Vec3]) -> f64 {
        const EDGES_PER_CHUNK: usize = 16384;
        let length =
            |&[a, b]: &[u32; 2]| vec3::norm(vec3::sub(vertices[a as usize], vertices[b as usize]));
        let partial_sums: Vec<f64> = self
            .endpoints
            .par_chunks(EDGES_PER_CHUNK)
            .map(|chunk| chunk.iter().map(length).sum())
            .collect();
        if self.endpoints.is_empty() {
            return f64::NAN;
        }
        partial_sums.iter().sum::<f64>() / self.len() as f64
    }
}

/// Every (edge, face) incidence as a key `upper << 32 | face`, grouped in rows by the edge's
/// lower endpoint (counting sort).
fn half_edges_by_lower_vertex(faces: &[[u32; 3]], vertex_count: usize) -> (Vec<usize>, Vec<u64>) {
    let mut counts = vec![0u32; vertex_count];
    for face in faces {
        face_edges(face).for_each(|(lower, _)| counts[lower as usize] += 1);
    }
    let offsets = offsets_from_counts(&counts);
    let mut cursor = offsets[..vertex_count].to_vec();
    let mut keys = vec![0u64; offsets[vertex_count]];
    for (f, face) in faces.iter().enumerate() {
        for (lower, upper) in face_edges(face) {
            keys[cursor[lower as usize]] = (upper as u64) << 32 | f as u64;
            cursor[lower as usize] += 1;
        }
    }
    (offsets, keys)
}

#[inline]
fn unpack(key: u64) -> (u32, u32) {
    ((key >> 32) as u32, key as u32)
}

fn remove_duplicates_in_sorted_rows(csr: Csr) -> Csr {
    let mut offsets = Vec::with_capacity(csr.offsets.len());
    let mut indices = Vec::with_capacity(csr.indices.len());
    offsets.push(0);
    for row in 0..csr.len() {
        let start = indices.len();
        for &value in csr.row(row) {
            if indices.len() == start || indices.last() != Some(&value) {
                indices.push(value);
            }
        }
        offsets.push(indices.len());
    }
    Csr { offsets, indices }
}
