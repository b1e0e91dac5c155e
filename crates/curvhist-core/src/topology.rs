//! Mesh topology: vertex one-ring adjacency, vertex-face incidence and face adjacency as
//! compressed sparse rows (CSR), boundary vertices, edge statistics.

use crate::mesh::Mesh;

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
    /// Mean length of the unique edges.
    pub mean_edge_length: f64,
    pub edge_count: usize,
    pub boundary_edge_count: usize,
    /// Edges shared by more than two faces.
    pub non_manifold_edge_count: usize,
}

impl Topology {
    /// Build the topology of a mesh.
    pub fn build(mesh: &Mesh) -> Topology {
        let _ = mesh;
        unimplemented!("Topology::build")
    }
}
