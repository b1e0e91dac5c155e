//! Mesh topology: vertex one-ring adjacency, vertex-face incidence and face adjacency as
//! compressed sparse rows (CSR), boundary vertices, edge statistics.
//!
//! Everything is built by counting sorts over the faces (no hashing), so the cost is linear in
//! the mesh size. Degenerate faces are tolerated: a corner repeating an earlier corner of the
//! same face is ignored, and so is an edge from a vertex to itself.
//!
//! Row offsets are `u32`, like the indices: half the memory of `usize` offsets. A table that
//! would hold more than `u32::MAX` entries (more than 1.4 billion faces, or a non-manifold fan
//! of tens of thousands of faces on one edge, whose face adjacency grows with the square of the
//! fan) is refused with [`Error::TopologyTooLarge`] instead of overflowing.

use rayon::prelude::*;

use crate::cancel;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::vec3;

/// Compressed sparse rows: row `i` is `indices[offsets[i]..offsets[i + 1]]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Csr {
    pub offsets: Vec<u32>,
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
    /// Position in `indices` of the first entry of row `i`.
    #[inline]
    pub fn row_start(&self, i: usize) -> usize {
        self.offsets[i] as usize
    }
    /// Entries of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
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

/// Whether a build looks at the cancel flag ([`Topology::try_build`]) or not
/// ([`Topology::build`], for tests and tools that never cancel).
#[derive(Debug, Clone, Copy)]
struct Interrupt {
    enabled: bool,
}

impl Interrupt {
    /// [`cancel::check_every`] at item `index` of a serial loop.
    #[inline]
    fn check_every(self, index: usize) -> Result<()> {
        if self.enabled {
            cancel::check_every(index)
        } else {
            Ok(())
        }
    }

    /// [`cancel::check`], between phases and after a parallel phase that stopped early.
    fn check(self) -> Result<()> {
        if self.enabled {
            cancel::check()
        } else {
            Ok(())
        }
    }

    /// For a parallel phase's tasks: skip the work, [`Interrupt::check`] reports it after.
    #[inline]
    fn requested(self) -> bool {
        self.enabled && cancel::is_requested()
    }
}

impl Topology {
    /// Build the topology of a mesh. Non-manifold edges, isolated vertices, several
    /// components and degenerate faces are all accepted.
    ///
    /// Panics when a table would exceed 32-bit offsets (see the module documentation): for
    /// tests and tools; the library's own callers use [`Topology::try_build`].
    pub fn build(mesh: &Mesh) -> Topology {
        match Self::build_with(mesh, Interrupt { enabled: false }) {
            Ok(topology) => topology,
            Err(error) => panic!("{error}"),
        }
    }

    /// [`Topology::build`] that returns [`Error::TopologyTooLarge`] instead of panicking, and
    /// stops with [`Error::Cancelled`] (within a few thousand items of its loops) once
    /// [`crate::cancel::request`] was called.
    pub fn try_build(mesh: &Mesh) -> Result<Topology> {
        Self::build_with(mesh, Interrupt { enabled: true })
    }

    fn build_with(mesh: &Mesh, interrupt: Interrupt) -> Result<Topology> {
        let vertex_count = mesh.vertex_count();
        let faces = mesh.faces();
        // The stages are independent once the edges are known: run them side by side.
        let (vertex_faces, edges) = rayon::join(
            || vertex_faces(faces, vertex_count, interrupt),
            || EdgeTable::build(faces, vertex_count, interrupt),
        );
        let (vertex_faces, edges) = (vertex_faces?, edges?);
        interrupt.check()?;
        let ((vertex_neighbors, face_neighbors), (boundary_vertex, mean_edge_length)) = rayon::join(
            || {
                rayon::join(
                    || edges.vertex_neighbors(vertex_count, interrupt),
                    || edges.face_neighbors(faces.len(), interrupt),
                )
            },
            || {
                rayon::join(
                    || edges.boundary_vertices(vertex_count),
                    || edges.mean_length(mesh.vertices()),
                )
            },
        );
        let (vertex_neighbors, face_neighbors) = (vertex_neighbors?, face_neighbors?);
        interrupt.check()?;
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

/// Row offsets from row lengths (exclusive prefix sum); [`Error::TopologyTooLarge`] (naming
/// the table, `what`) when the total does not fit the `u32` offsets.
fn offsets_from_counts(counts: &[u32], what: &'static str) -> Result<Vec<u32>> {
    let total: u64 = counts.iter().map(|&count| u64::from(count)).sum();
    if total > u64::from(u32::MAX) {
        return Err(Error::TopologyTooLarge { what, entries: total });
    }
    let mut offsets = Vec::with_capacity(counts.len() + 1);
    let mut running = 0u32;
    offsets.push(0);
    for &count in counts {
        running += count; // no overflow: the total fits
        offsets.push(running);
    }
    Ok(offsets)
}

/// Append `value` to row `row` of a CSR being filled: `cursor[row]` is the row's next free
/// position.
#[inline]
fn push_to_row(indices: &mut [u32], cursor: &mut [u32], row: usize, value: u32) {
    indices[cursor[row] as usize] = value;
    cursor[row] += 1;
}

/// Apply `f` to every row of a CSR-shaped buffer, rows in parallel (rows are disjoint); the
/// tasks not yet started skip their rows once a stop is requested.
fn par_for_each_row<T: Send, F: Fn(&mut [T]) + Sync>(
    offsets: &[u32],
    data: &mut [T],
    f: &F,
    interrupt: Interrupt,
) {
    const ROWS_PER_TASK: usize = 8192;
    let rows = offsets.len() - 1;
    let base = offsets[0] as usize;
    let range = |row: usize| offsets[row] as usize - base..offsets[row + 1] as usize - base;
    if rows <= ROWS_PER_TASK {
        if !interrupt.requested() {
            (0..rows).for_each(|row| f(&mut data[range(row)]));
        }
        return;
    }
    let middle = rows / 2;
    let (left, right) = data.split_at_mut(offsets[middle] as usize - base);
    rayon::join(
        || par_for_each_row(&offsets[..=middle], left, f, interrupt),
        || par_for_each_row(&offsets[middle..], right, f, interrupt),
    );
}

/// Faces of each vertex; filling in face order leaves every row sorted.
fn vertex_faces(faces: &[[u32; 3]], vertex_count: usize, interrupt: Interrupt) -> Result<Csr> {
    let mut counts = vec![0u32; vertex_count];
    for (f, face) in faces.iter().enumerate() {
        interrupt.check_every(f)?;
        distinct_corners(face).for_each(|v| counts[v as usize] += 1);
    }
    let offsets = offsets_from_counts(&counts, "vertex-face incidences")?;
    drop(counts);
    let mut cursor = offsets[..vertex_count].to_vec();
    let mut indices = vec![0u32; offsets[vertex_count] as usize];
    for (f, face) in faces.iter().enumerate() {
        interrupt.check_every(f)?;
        for v in distinct_corners(face) {
            push_to_row(&mut indices, &mut cursor, v as usize, f as u32);
        }
    }
    Ok(Csr { offsets, indices })
}

/// The unique edges, sorted by (lower, upper) endpoint, with the distinct faces of each.
struct EdgeTable {
    endpoints: Vec<[u32; 2]>,
    faces: Csr,
}

impl EdgeTable {
    fn build(faces: &[[u32; 3]], vertex_count: usize, interrupt: Interrupt) -> Result<EdgeTable> {
        let (offsets, mut keys) = half_edges_by_lower_vertex(faces, vertex_count, interrupt)?;
        par_for_each_row(&offsets, &mut keys, &|row: &mut [u64]| row.sort_unstable(), interrupt);
        interrupt.check()?;

        let mut endpoints = Vec::with_capacity(keys.len() / 2);
        let mut edge_offsets = Vec::with_capacity(keys.len() / 2 + 1);
        let mut edge_faces = Vec::with_capacity(keys.len());
        for lower in 0..vertex_count {
            interrupt.check_every(lower)?;
            let row = &keys[offsets[lower] as usize..offsets[lower + 1] as usize];
            for (i, &key) in row.iter().enumerate() {
                let (upper, face) = unpack(key);
                let previous = (i > 0).then(|| unpack(row[i - 1]));
                if previous.map(|(u, _)| u) != Some(upper) {
                    // fits: at most one edge and one face entry per key, keys.len() <= u32::MAX
                    edge_offsets.push(edge_faces.len() as u32);
                    endpoints.push([lower as u32, upper]);
                    edge_faces.push(face);
                } else if previous.map(|(_, f)| f) != Some(face) {
                    edge_faces.push(face);
                }
            }
        }
        edge_offsets.push(edge_faces.len() as u32);
        Ok(EdgeTable { endpoints, faces: Csr { offsets: edge_offsets, indices: edge_faces } })
    }

    fn len(&self) -> usize {
        self.endpoints.len()
    }

    fn count_with_faces(&self, predicate: impl Fn(usize) -> bool) -> usize {
        (0..self.len()).filter(|&e| predicate(self.faces.row(e).len())).count()
    }

    /// One-ring rows. Edges come sorted by lower endpoint, so each row receives first its
    /// lower neighbours in ascending order, then its upper ones: rows are sorted as filled.
    fn vertex_neighbors(&self, vertex_count: usize, interrupt: Interrupt) -> Result<Csr> {
        let mut counts = vec![0u32; vertex_count];
        for (edge, &[a, b]) in self.endpoints.iter().enumerate() {
            interrupt.check_every(edge)?;
            counts[a as usize] += 1;
            counts[b as usize] += 1;
        }
        let offsets = offsets_from_counts(&counts, "vertex one-rings")?;
        drop(counts);
        let mut cursor = offsets[..vertex_count].to_vec();
        let mut indices = vec![0u32; offsets[vertex_count] as usize];
        for (edge, &[a, b]) in self.endpoints.iter().enumerate() {
            interrupt.check_every(edge)?;
            push_to_row(&mut indices, &mut cursor, a as usize, b);
            push_to_row(&mut indices, &mut cursor, b as usize, a);
        }
        Ok(Csr { offsets, indices })
    }

    /// Faces sharing an edge with each face; a face touching another along two edges (folded
    /// degenerate faces) lists it once.
    fn face_neighbors(&self, face_count: usize, interrupt: Interrupt) -> Result<Csr> {
        let mut counts = vec![0u32; face_count];
        for edge in 0..self.len() {
            interrupt.check_every(edge)?;
            let sharing = self.faces.row(edge);
            let others = sharing.len() as u32 - 1;
            // saturating: a count past u32::MAX makes the total too large, refused below
            sharing
                .iter()
                .for_each(|&f| counts[f as usize] = counts[f as usize].saturating_add(others));
        }
        let offsets = offsets_from_counts(&counts, "face adjacencies")?;
        drop(counts);
        let mut cursor = offsets[..face_count].to_vec();
        let mut indices = vec![0u32; offsets[face_count] as usize];
        for edge in 0..self.len() {
            interrupt.check_every(edge)?;
            let sharing = self.faces.row(edge);
            for &f in sharing {
                for &g in sharing.iter().filter(|&&g| g != f) {
                    push_to_row(&mut indices, &mut cursor, f as usize, g);
                }
            }
        }
        drop(cursor);
        par_for_each_row(&offsets, &mut indices, &|row: &mut [u32]| row.sort_unstable(), interrupt);
        interrupt.check()?;
        remove_duplicates_in_sorted_rows(Csr { offsets, indices }, interrupt)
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
fn half_edges_by_lower_vertex(
    faces: &[[u32; 3]],
    vertex_count: usize,
    interrupt: Interrupt,
) -> Result<(Vec<u32>, Vec<u64>)> {
    let mut counts = vec![0u32; vertex_count];
    for (f, face) in faces.iter().enumerate() {
        interrupt.check_every(f)?;
        face_edges(face).for_each(|(lower, _)| counts[lower as usize] += 1);
    }
    let offsets = offsets_from_counts(&counts, "edge-face incidences")?;
    drop(counts);
    let mut cursor = offsets[..vertex_count].to_vec();
    let mut keys = vec![0u64; offsets[vertex_count] as usize];
    for (f, face) in faces.iter().enumerate() {
        interrupt.check_every(f)?;
        for (lower, upper) in face_edges(face) {
            let row = lower as usize;
            keys[cursor[row] as usize] = (upper as u64) << 32 | f as u64;
            cursor[row] += 1;
        }
    }
    Ok((offsets, keys))
}

#[inline]
fn unpack(key: u64) -> (u32, u32) {
    ((key >> 32) as u32, key as u32)
}

/// Rows without their repeated entries, in place (each row's distinct entries moved to the
/// front of the space left by the earlier rows).
fn remove_duplicates_in_sorted_rows(csr: Csr, interrupt: Interrupt) -> Result<Csr> {
    let Csr { mut offsets, mut indices } = csr;
    let mut kept = 0usize;
    let mut row_start = 0usize;
    for row in 0..offsets.len() - 1 {
        interrupt.check_every(row)?;
        let row_end = offsets[row + 1] as usize;
        let new_start = kept;
        for position in row_start..row_end {
            let value = indices[position];
            if kept == new_start || indices[kept - 1] != value {
                indices[kept] = value;
                kept += 1;
            }
        }
        row_start = row_end;
        offsets[row + 1] = kept as u32; // kept <= row_end: fits
    }
    indices.truncate(kept);
    indices.shrink_to_fit();
    Ok(Csr { offsets, indices })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_up_to_u32_max_fit_and_one_more_is_refused() {
        assert_eq!(offsets_from_counts(&[3, 0, 2], "t").unwrap(), vec![0, 3, 3, 5]);
        let full = offsets_from_counts(&[u32::MAX - 1, 1], "t").unwrap();
        assert_eq!(full, vec![0, u32::MAX - 1, u32::MAX]);
        let over = offsets_from_counts(&[u32::MAX, 1], "rows").unwrap_err();
        assert_eq!(over, Error::TopologyTooLarge { what: "rows", entries: 1 << 32 });
    }

    #[test]
    fn repeated_entries_leave_their_rows_in_place() {
        let csr = Csr { offsets: vec![0, 3, 3, 6], indices: vec![1, 1, 2, 0, 4, 4] };
        let unique = remove_duplicates_in_sorted_rows(csr, Interrupt { enabled: false }).unwrap();
        assert_eq!(unique, Csr { offsets: vec![0, 2, 2, 4], indices: vec![1, 2, 0, 4] });
    }
}
