//! Load-time repair: weld exactly coincident vertices, drop degenerate and duplicate faces and
//! unreferenced vertices, make face orientation consistent per connected component (outward
//! where the component is closed). Everything done is counted in [`RepairReport`].

use crate::error::Result;
use crate::mesh::Mesh;
use crate::Vec3;

/// Which repairs to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RepairOptions {
    /// Merge vertices with bit-identical coordinates (STL is a triangle soup).
    pub weld: bool,
    /// Make orientation consistent per component, outward on closed ones.
    pub orient: bool,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions { weld: true, orient: true }
    }
}

/// What repair did and what it found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RepairReport {
    pub welded_vertices: usize,
    pub degenerate_faces: usize,
    pub duplicate_faces: usize,
    pub unreferenced_vertices: usize,
    pub flipped_faces: usize,
    pub components: usize,
    pub closed_components: usize,
    /// Components whose orientation could not be made consistent (e.g. Moebius strips).
    pub non_orientable_components: usize,
    pub boundary_edges: usize,
    pub non_manifold_edges: usize,
}

/// A repaired mesh with the maps back to the input.
#[derive(Debug, Clone)]
pub struct Repaired {
    pub mesh: Mesh,
    pub report: RepairReport,
    /// For each input vertex, its index in the repaired mesh (`u32::MAX` if dropped).
    pub vertex_map: Vec<u32>,
    /// For each repaired face, the index of the input face it came from.
    pub face_origin: Vec<u32>,
}

/// Repair a mesh given as raw arrays (indices already validated by [`Mesh::new`]).
pub fn repair(mesh: Mesh, options: RepairOptions) -> Result<Repaired> {
    let _ = (mesh, options);
    let _: Option<Vec3> = None;
    unimplemented!()
}
